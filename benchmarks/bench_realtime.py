"""Real-time pacing at 200 Hz: how late frames are released against their wall-clock
deadlines when a card is flown with `--realtime` (R = 1), in-process and over UDP lockstep to
a `harness ground` process, next to a baseline measured in the same run: the pacer alone
(the same sleeps, no flight), which is what the operating system gives any 200 Hz loop on
this machine at this moment. The goal of issue 23 is p99 lateness under 2 ms.

A third leg flies the in-process run piloted (`--pilot`) while another process floods it
with 5000 MANUAL_CONTROL a second from the ground station's address: its p99 against the
quiet in-process leg's is the flood's cost.

Prints p50/p99/max lateness (ms), overruns (frames released more than one 5 ms period late)
and the ratio of each leg's p99 to the baseline's, and the load average (the machine is
shared: a loaded machine inflates every leg, the baseline too).

Run: PYTHONPATH=$PWD python benchmarks/bench_realtime.py [--seconds 30] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import socket
import tempfile
import time
from pathlib import Path

from harness.cards.loading import parse_card
from harness.flight import pacing
from harness.flight.condition import controller_design, prepare_condition
from harness.flight.pacing import Pacer
from harness.flight.pilot import StickScaling
from harness.flight.runner import LiveOptions, fly_once
from harness.link.gcs import parse_gcs_url

FLOOD_HZ = 5000

CARD = """
id: bench-realtime
title: "Real-time pacing bench: pitch and roll doublets at the AirSTAR condition"
objective: "Fly long enough at R = 1 for the pacing percentiles to mean something."
condition: {{alt_ft: 800, alpha_deg: 3.0}}
controllers:
  - {{name: adaptive, law: dfmrac_alr}}
duration_s: {seconds}
inputs:
  q:
    - {{kind: doublet, start_s: 1.0, width_s: 1.0, amplitude_deg_s: 5.0}}
  p:
    - {{kind: doublet, start_s: 4.0, width_s: 1.0, amplitude_deg_s: 10.0}}
environment: {{seed: 1}}
"""


def baseline(seconds: float, dt: float) -> dict:
    """The pacer with nothing to do between deadlines."""
    pacer = Pacer(dt, 1.0)
    for k in range(int(round(seconds / dt))):
        pacer.wait(k)
    return pacer.stats()


def flood(sock: socket.socket, stop, rate_hz: float = FLOOD_HZ) -> None:
    """A ground station on `sock`: waits for the vehicle's telemetry, then sends it
    MANUAL_CONTROL (a stick inside the deadband: read and parsed, flying nothing, so the
    flight is the quiet leg's) at `rate_hz` until `stop` is set."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    packet = mav.manual_control_encode(1, 0, 30, 500, 0, 0).pack(mav)
    sock.settimeout(60)
    _, vehicle = sock.recvfrom(65535)
    t0, sent = time.perf_counter(), 0
    while not stop.is_set():
        due = int((time.perf_counter() - t0) * rate_hz)
        for _ in range(due - sent):
            sock.sendto(packet, vehicle)
        sent = max(sent, due)
        time.sleep(0.001)


def flooded_leg(card, cond, spec, design) -> dict:
    """The in-process leg, piloted, under a MANUAL_CONTROL flood from another process."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    url = parse_gcs_url(f"udpout:127.0.0.1:{sock.getsockname()[1]}")
    stop = multiprocessing.Event()
    flooder = multiprocessing.Process(target=flood, args=(sock, stop), daemon=True)
    flooder.start()
    try:
        _, flight = fly_once(card, cond, spec, design, "in_process", telemetry=(url,),
                             live=LiveOptions(rate=1.0, stick=StickScaling()))
    finally:
        stop.set()
        flooder.join(5)
        sock.close()
    assert flight.completed, flight.verdict
    return {**flight.pacing, "stick_accepted": flight.link["stick"]["accepted"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    card = parse_card(CARD.format(seconds=args.seconds), "bench-realtime.yaml")
    cond = prepare_condition(card)
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    design_path = Path(tempfile.gettempdir()) / f"bench-realtime-{os.getpid()}.json"
    design_path.write_text(json.dumps(design))
    live = LiveOptions(rate=1.0)
    rows: dict[str, dict] = {}
    try:
        rows["baseline (pacer alone)"] = baseline(args.seconds, 1 / 200)
        for transport in ("in_process", "udp"):
            path = design_path if transport == "udp" else None
            _, flight = fly_once(card, cond, spec, design, transport, path, live=live)
            assert flight.completed, flight.verdict
            rows[transport] = flight.pacing
        rows[f"in_process + {FLOOD_HZ} Hz stick"] = flooded_leg(card, cond, spec, design)
    finally:
        design_path.unlink(missing_ok=True)
    base_p99 = rows["baseline (pacer alone)"]["lateness_ms"]["p99"]
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"seconds": args.seconds, "loadavg": load, "legs": rows,
                          "p99_ratio_to_baseline": {k: v["lateness_ms"]["p99"] / base_p99
                                                    for k, v in rows.items()}}))
        return
    print(f"{args.seconds:g} s card at R = 1, 200 Hz; load average {load[0]:.1f} "
          f"({os.cpu_count()} cores)")
    for name, stats in rows.items():
        ratio = stats["lateness_ms"]["p99"] / base_p99
        print(f"  {name:24s} {pacing.describe(stats)}; p99 {ratio:.2f}x baseline")


if __name__ == "__main__":
    main()
