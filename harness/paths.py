"""Where the repository's files and NASA's shared source data live."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
AIRCRAFT_ROOT = REPO_ROOT / "aircraft"
T2_MODEL_NAME = "gtm_t2"


def shared_data_dir() -> Path:
    """NASA GTM T2 source data (``../shared/data/gtm_t2`` beside the repo, or $GTM_T2_DATA)."""
    env = os.environ.get("GTM_T2_DATA")
    if env:
        return Path(env)
    return REPO_ROOT.parent / "shared" / "data" / "gtm_t2"
