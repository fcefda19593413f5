"""One flight, one core (harness.core.threads): after `one_core()` every OpenBLAS library
loaded in the process (numpy's and scipy's bundled ones) runs one thread, and the processes
it starts get the one-thread environment."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from harness.core.threads import ONE_CORE_ENV, loaded_openblas, one_core_env

GETTERS = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
           "openblas_get_num_threads64_", "openblas_get_num_threads")

CHILD = """
import ctypes, json, os, sys
os.environ.pop("OPENBLAS_NUM_THREADS", None)
os.environ.pop("OMP_NUM_THREADS", None)
import numpy, scipy.linalg  # their OpenBLAS libraries, started with their default pools
from harness.core.threads import loaded_openblas, one_core
getters = GETTERS_HERE
def threads():
    out = {}
    for path in loaded_openblas():
        lib = ctypes.CDLL(path)
        for name in getters:
            if hasattr(lib, name):
                getattr(lib, name).restype = ctypes.c_int
                out[path] = getattr(lib, name)()
                break
    return out
before = threads()
limited = one_core()
print(json.dumps({"before": before, "after": threads(), "limited": limited,
                  "env": os.environ.get("OPENBLAS_NUM_THREADS")}))
""".replace("GETTERS_HERE", repr(GETTERS))


def test_one_core_limits_every_loaded_openblas_pool_to_one_thread():
    import json

    if not loaded_openblas():
        pytest.skip("no OpenBLAS mapped on this platform")
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                         timeout=120, check=True)
    data = json.loads(out.stdout.splitlines()[-1])
    assert data["after"] and set(data["after"].values()) == {1}
    if (os.cpu_count() or 1) > 1:  # the default pools use the cores: the limit changed them
        assert max(data["before"].values()) > 1
    assert data["limited"] == len(data["after"])
    assert data["env"] == "1"


def test_the_one_core_environment_is_what_a_ground_subprocess_gets():
    env = one_core_env({"PATH": "/bin", "OPENBLAS_NUM_THREADS": "8"})
    assert env["PATH"] == "/bin"
    assert {k: env[k] for k in ONE_CORE_ENV} == ONE_CORE_ENV


CAMPAIGN_CHILD = """
import ctypes, json, os, tempfile
os.environ.pop("OPENBLAS_NUM_THREADS", None)
os.environ.pop("OMP_NUM_THREADS", None)
from pathlib import Path
import numpy, scipy.linalg
from harness.campaigns.campaign import run_campaign
from harness.cards.loading import load_card
from harness.core.threads import loaded_openblas
from harness.flight.condition import prepare_condition
getters = GETTERS_HERE
def threads():
    out = []
    for path in loaded_openblas():
        lib = ctypes.CDLL(path)
        for name in getters:
            if hasattr(lib, name):
                getattr(lib, name).restype = ctypes.c_int
                out.append(getattr(lib, name)())
                break
    return out
card = load_card(Path(CARD_HERE))
seen = [threads()]
with tempfile.TemporaryDirectory() as tmp:
    run_campaign(card, prepare_condition(card), card.dispersions, 1, 1, Path(tmp), None,
                 progress=False, on_result=lambda row: seen.append(threads()))
print(json.dumps(seen))
""".replace("GETTERS_HERE", repr(GETTERS))


def test_a_campaign_without_a_cluster_flies_on_one_thread_per_pool():
    """`harness campaign --workers 1` flies in the command's thread (no client): one native
    thread per pool there too, as a Dask worker's thread and `harness bench campaign` fly."""
    import json

    from harness.core.paths import REPO_ROOT

    if not loaded_openblas():
        pytest.skip("no OpenBLAS mapped on this platform")
    card = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
    out = subprocess.run([sys.executable, "-c", CAMPAIGN_CHILD.replace("CARD_HERE",
                                                                       repr(str(card)))],
                         capture_output=True, text=True, timeout=300, check=True)
    before, *runs = json.loads(out.stdout.splitlines()[-1])
    if (os.cpu_count() or 1) > 1:
        assert max(before) > 1  # the default pools: the campaign had something to limit
    assert len(runs) == 2 and all(set(r) == {1} for r in runs), runs
