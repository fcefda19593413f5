"""Python's cyclic garbage collector around the frame loops.

A flight's frames allocate and drop small objects that reference counting frees at once; the
cyclic collector meanwhile walks, at each full collection, every container the process holds
(the loaded libraries', a run's records): a pause of tens of milliseconds, several frames of
a 200 Hz loop and of a real-time run's deadlines. So a flight runs with the collector paused
(`collector_paused`), and a long-lived server moves what it loaded at its start out of the
collector's view (`freeze_loaded`)."""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_lock = threading.Lock()
_holders = 0  # blocks inside `collector_paused` (of every thread)
_was_enabled = True
_frozen = False  # `freeze_loaded` has run in this process


@contextmanager
def collector_paused() -> Iterator[None]:
    """The block with the cyclic collector off; back as it was when the last block of any
    thread ends (the cycles the block left are collected by the next collection then)."""
    global _holders, _was_enabled
    with _lock:
        if _holders == 0:
            _was_enabled = gc.isenabled()
            gc.disable()
        _holders += 1
    try:
        yield
    finally:
        with _lock:
            _holders -= 1
            if _holders == 0 and _was_enabled:
                gc.enable()


def freeze_loaded() -> None:
    """The first call in a process: collect once, then keep every object alive now (the
    imports, a loaded law) out of the later collections (`gc.freeze`), for a process whose
    collector stays on between its runs. Later calls do nothing: what is frozen is never
    collected, so only what a process loaded at its start is."""
    global _frozen
    if not _frozen:
        gc.collect()
        gc.freeze()
        _frozen = True
