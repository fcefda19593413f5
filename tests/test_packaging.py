"""The package as a user installs it: the wheel carries the T2 model as package data and
`python -m harness` runs the CLI. The wheel installed (not editable) into a fresh venv and
flown from a folder outside the repository is CI's `.ci/wheel-check`."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

from harness.core import paths

AIRCRAFT_SOURCE = paths.REPO_ROOT / "aircraft"


def test_the_wheel_carries_the_model_as_package_data(tmp_path: Path) -> None:
    """Every file of the repo's aircraft/ is in the wheel, byte for byte, under
    harness/aircraft_data/ (where `harness.core.paths` finds it installed); no top-level
    aircraft/."""
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                    str(tmp_path), str(paths.REPO_ROOT)], check=True, capture_output=True,
                   timeout=300)
    (wheel,) = tmp_path.glob("airstar_harness-*.whl")
    sources = sorted(p for p in AIRCRAFT_SOURCE.rglob("*") if p.is_file())
    assert any(p.name == "t2_params.json" for p in sources)
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        for src in sources:
            name = f"harness/{paths.AIRCRAFT_DATA}/{src.relative_to(AIRCRAFT_SOURCE).as_posix()}"
            assert z.read(name) == src.read_bytes(), name
        assert "harness/__main__.py" in names
        assert not [n for n in names if n.startswith("aircraft/")]


def test_a_checkout_flies_its_own_aircraft_folder() -> None:
    """From the source tree (tests, editable installs) the model is the repo's aircraft/, the
    folder `harness generate-model` writes: a regenerated model flies without reinstalling."""
    assert paths.AIRCRAFT_ROOT == AIRCRAFT_SOURCE
    assert (paths.AIRCRAFT_ROOT / paths.T2_MODEL_NAME / "t2_params.json").is_file()


def test_python_m_harness_is_the_cli() -> None:
    res = subprocess.run([sys.executable, "-m", "harness", "--version"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.startswith("harness "), res.stderr
    res = subprocess.run([sys.executable, "-m", "harness", "no-such-command"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "invalid choice" in res.stderr
