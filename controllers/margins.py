"""Single-loop stability margins of a state-feedback loop broken at one plant input.

Loop i: all other inputs stay closed (u_j = -F_j x), input i is cut, and the loop transfer is
L_i(s) = F_i (sI - A_i)^-1 b_i with A_i = A - sum_{j != i} b_j F_j (negative feedback).
Gain margin: -20 log10|L| at each crossing of the negative real axis (> 0: gain may rise by that
much, < 0: it may fall); phase margin: 180 deg + arg L at each |L| = 1 crossing; delay margin:
PM (rad) / omega_c. The smallest of each is reported; None means "no crossing" (infinite).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

DEFAULT_FREQUENCIES = np.logspace(-3, 3, 6001)  # rad/s


@dataclass(frozen=True)
class LoopMargin:
    """Margins of one loop broken at the plant input (None: infinite, no crossing)."""

    loop: str
    gain_margin_db: float | None          # smallest |margin| of the up/down margins
    gain_margin_up_db: float | None       # allowed gain increase
    gain_margin_down_db: float | None     # allowed gain decrease (reported as a positive dB)
    phase_margin_deg: float | None
    crossover_rad_s: float | None         # gain crossover of the worst phase margin
    delay_margin_s: float | None          # min over crossovers of PM / omega_c

    def to_dict(self) -> dict:
        return asdict(self)


def loop_response(a: np.ndarray, b: np.ndarray, f: np.ndarray, i: int,
                  w: np.ndarray = DEFAULT_FREQUENCIES) -> np.ndarray:
    """L_i(j w) of loop i broken at input i (complex, shape (len(w),))."""
    others = [j for j in range(b.shape[1]) if j != i]
    a_i = a - b[:, others] @ f[others, :]
    n = a.shape[0]
    mats = (1j * w)[:, None, None] * np.eye(n)[None] - a_i[None]
    rhs = np.broadcast_to(b[:, i].astype(complex), (len(w), n))[..., None]
    sol = np.linalg.solve(mats, rhs)[..., 0]
    return sol @ f[i, :]


def _crossings(values: np.ndarray) -> np.ndarray:
    return np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]


def margins_from_response(name: str, w: np.ndarray, loop: np.ndarray) -> LoopMargin:
    """Margins of a sampled loop frequency response (crossings refined by linear interpolation)."""
    mag_db = 20.0 * np.log10(np.maximum(np.abs(loop), 1e-300))
    logw = np.log(w)
    pms, wcs = [], []
    for k in _crossings(mag_db):
        s = mag_db[k] / (mag_db[k] - mag_db[k + 1])
        wc = float(np.exp(logw[k] + s * (logw[k + 1] - logw[k])))
        lc = loop[k] + s * (loop[k + 1] - loop[k])
        pm = float(np.degrees(np.angle(-lc)))  # 180 + arg L, wrapped to (-180, 180]
        pms.append(pm)
        wcs.append(wc)
    ups, downs = [], []
    im = loop.imag
    for k in _crossings(im):
        s = im[k] / (im[k] - im[k + 1])
        re = loop[k].real + s * (loop[k + 1].real - loop[k].real)
        if re < 0.0:
            gm = -20.0 * np.log10(-re)
            (ups if gm > 0 else downs).append(abs(gm))
    up = min(ups) if ups else None
    down = min(downs) if downs else None
    gms = [g for g in (up, down) if g is not None]
    if pms:
        worst = int(np.argmin(pms))
        pm, wc = pms[worst], wcs[worst]
        dms = [np.radians(p) / c for p, c in zip(pms, wcs, strict=True)]
        dm = float(min(dms))
    else:
        pm = wc = dm = None
    return LoopMargin(name, min(gms) if gms else None, up, down, pm, wc, dm)


def loop_margins(a: np.ndarray, b: np.ndarray, f: np.ndarray, names: list[str] | tuple[str, ...],
                 w: np.ndarray = DEFAULT_FREQUENCIES) -> list[LoopMargin]:
    """Margins of every loop of u = -F x on dx/dt = A x + B u, broken one at a time at the input."""
    return [margins_from_response(name, w, loop_response(a, b, f, i, w))
            for i, name in enumerate(names)]
