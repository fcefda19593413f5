"""Recording of runs: Parquet time histories and a manifest JSON per run.

Layout of a result set (one folder per card, one per controller)::

    RESULTS/results.json                           all cards' metrics and criteria
    RESULTS/<card-id>/<controller>/time_history.parquet
    RESULTS/<card-id>/<controller>/manifest.json

The manifest holds the card hash, seed, software versions, verdict and the SHA-256 of the
time history's values (`history_sha256`, independent of the Parquet writer), so two runs
can be compared by hash. It holds no wall-clock time: the same card and seed give the same
manifest, byte for byte.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import platform
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from harness import __version__
from harness.errors import HarnessError
from harness.inputfiles import read_json_file

HISTORY_FILE = "time_history.parquet"
MANIFEST_FILE = "manifest.json"
RESULTS_FILE = "results.json"
_VERSIONED = ("numpy", "pandas", "pyarrow", "scipy", "pydantic", "jsbsim", "pymavlink")


def run_dir(results_dir: str | Path, card_id: str, controller: str) -> Path:
    """Folder of one run inside a result set."""
    return Path(results_dir) / card_id / controller


def history_sha256(history: pd.DataFrame) -> str:
    """SHA-256 over column names, dtypes and values (C order, native little-endian)."""
    digest = hashlib.sha256()
    for name in history.columns:
        col = history[name].to_numpy()
        digest.update(f"{name}\0{col.dtype.str}\0".encode())
        if col.dtype == object:
            digest.update("\0".join(map(str, col)).encode())
        else:
            digest.update(np.ascontiguousarray(col).astype(col.dtype.newbyteorder("<")).tobytes())
    return digest.hexdigest()


def software_versions() -> dict[str, str]:
    """Versions of Python, the harness and the packages a run depends on."""
    out = {"python": platform.python_version(), "harness": __version__}
    for name in _VERSIONED:
        try:
            out[name] = str(importlib.import_module(name).__version__)
        except (ImportError, AttributeError):
            out[name] = "not installed"
    return out


def write_run(results_dir: str | Path, card, controller: str, history: pd.DataFrame,
              verdict: str, verdict_detail: str = "", extra: Mapping | None = None,
              csv: bool = False) -> Path:
    """Write one run's time history and manifest; return the manifest path.

    `card` is a `harness.cards.Card`; `controller` one of its controller names; `verdict`
    ``completed`` or ``knock-it-off:<limit>`` with `verdict_detail` its one-line description.
    """
    spec = next((c for c in card.controllers if c.name == controller), None)
    if spec is None:
        raise HarnessError(f"card {card.id} has no controller {controller!r}")
    folder = run_dir(results_dir, card.id, controller)
    folder.mkdir(parents=True, exist_ok=True)
    history.to_parquet(folder / HISTORY_FILE, index=False)
    if csv:
        history.to_csv(folder / "time_history.csv", index=False)
    t = history["t"].to_numpy() if "t" in history and len(history) else np.zeros(1)
    manifest = {
        "card_id": card.id,
        "card_file": str(card.path) if card.path else None,
        "card_sha256": card.sha256,
        "seed": card.seed,
        "controller": spec.model_dump(mode="json"),
        "verdict": verdict,
        "verdict_detail": verdict_detail,
        "frames": int(len(history)),
        "flown_s": float(t[-1] - t[0]),
        "columns": list(map(str, history.columns)),
        "history_file": HISTORY_FILE,
        "history_sha256": history_sha256(history),
        "versions": software_versions(),
        **(dict(extra) if extra else {}),
    }
    path = folder / MANIFEST_FILE
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return path


def read_run(folder: str | Path) -> tuple[dict, pd.DataFrame]:
    """Manifest and time history of a run folder; HarnessError if missing or altered."""
    folder = Path(folder)
    manifest = read_json_file(folder / MANIFEST_FILE, "manifest", non_finite=True)
    if not isinstance(manifest, dict):
        raise HarnessError(f"run {folder}: its manifest is not a JSON object")
    try:
        history = pd.read_parquet(folder / str(manifest.get("history_file", HISTORY_FILE)))
    except (OSError, ValueError) as exc:
        raise HarnessError(f"cannot read run {folder}: {exc}") from None
    if history_sha256(history) != manifest.get("history_sha256"):
        raise HarnessError(f"run {folder}: time history does not match its manifest hash")
    return manifest, history
