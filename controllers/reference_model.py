"""The reference model's frame (eq 4): x_m' = A_m x_m + B_m r discretized exactly for a command
held over the control frame, shared by the laws' servo (`controllers.baseline.RateServo`) and
the analyses that simulate the reference model (`controllers.analysis.design_excursion`,
`controllers.requirements.step_time`)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def reference_model_zoh(a_m: np.ndarray, b_m: np.ndarray, dt_s: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (n, n), Gamma (n, r)) of the reference model x_m' = A_m x_m + B_m r (eq 4) for a
    command r held over a frame of dt_s: the exact discretization, the blocks of
    expm([[A_m, B_m], [0, 0]] dt_s). Computed once per (A_m, B_m, dt_s) in a process (a law
    is built per run); the arrays are read-only."""
    a = np.ascontiguousarray(a_m, dtype=float)
    b = np.ascontiguousarray(b_m, dtype=float)
    return _reference_model_zoh(a.tobytes(), b.tobytes(), a.shape[0], float(dt_s))


@lru_cache(maxsize=64)
def _reference_model_zoh(a_bytes: bytes, b_bytes: bytes, n: int, dt_s: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    import scipy.linalg  # here: once per reference model in a process

    a = np.frombuffer(a_bytes).reshape(n, n)
    b = np.frombuffer(b_bytes).reshape(n, -1)
    blk = np.zeros((n + b.shape[1], n + b.shape[1]))
    blk[:n, :n], blk[:n, n:] = a, b
    phi = scipy.linalg.expm(blk * dt_s)
    out = phi[:n, :n].copy(), phi[:n, n:].copy()
    for x in out:
        x.flags.writeable = False
    return out
