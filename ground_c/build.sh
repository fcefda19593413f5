#!/usr/bin/env bash
# Build the C ground program: generate the MAVLink 2 C headers from the ardupilotmega dialect
# shipped with pymavlink (mavgen; never committed), then compile with gcc (C11, libm).
#   ground_c/build.sh [OUT_DIR]      (default: build/ground_c) -> OUT_DIR/airstar_ground
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/../build/ground_c}"
mkdir -p "$out"
python="${PYTHON:-python3}"
dialect="$("$python" -c 'import os, pymavlink; print(os.path.join(os.path.dirname(pymavlink.__file__), "dialects", "v20", "ardupilotmega.xml"))')"
if [ ! -f "$out/mavlink/ardupilotmega/mavlink.h" ] || [ "$dialect" -nt "$out/mavlink/ardupilotmega/mavlink.h" ]; then
    "$python" -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 --output="$out/mavlink" "$dialect" >/dev/null
fi
# the same IEEE arithmetic as the Python ground: no FMA contraction, no fast-math
"${CC:-gcc}" -std=c11 -O2 -Wall -Wextra -Wno-address-of-packed-member -ffp-contract=off \
    -fno-fast-math -I"$out/mavlink" -o "$out/airstar_ground" "$here/airstar_ground.c" -lm
echo "$out/airstar_ground"
