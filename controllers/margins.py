"""Single-loop stability margins of a state-feedback loop broken at one plant input.

Loop i: all other inputs stay closed (u_j = -F_j x), input i is cut, and the loop transfer is
L_i(s) = F_i (sI - A_i)^-1 b_i with A_i = A - sum_{j != i} b_j F_j (negative feedback).
Gain margin: -20 log10|L| at each crossing of the negative real axis (> 0: gain may rise by that
much, < 0: it may fall); phase margin: 180 deg - |arg L| (arg in (-180, 180]) at each |L| = 1
crossing, i.e. the phase change of either sign that reaches -1; delay margin: the extra phase
lag (180 deg + arg L) / omega_c. The smallest of each is reported; None: no crossing (infinite).
For all inputs at once: the balanced disk margin (structured, python-control's `disk_margins`;
the unstructured bound alongside under its own name), and the common input delay margin.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

DEFAULT_FREQUENCIES = np.logspace(-4, 3, 7001)  # rad/s
DISK_FREQUENCIES = np.logspace(-4, 3, 71)  # rad/s, coarse grid of the structured disk margin
REFINE_POINTS = 41  # frequencies about each of its two lowest minima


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


def plant_response(a: np.ndarray, b: np.ndarray, w: np.ndarray = DEFAULT_FREQUENCIES
                   ) -> np.ndarray:
    """(j w I - A)^-1 B, shape (len(w), n, m)."""
    n, m = b.shape
    mats = (1j * w)[:, None, None] * np.eye(n)[None] - a[None]
    return np.linalg.solve(mats, np.broadcast_to(b.astype(complex), (len(w), n, m)))


def broken_loop(loops: np.ndarray, i: int) -> np.ndarray:
    """Scalar loop at input i with the other inputs closed, from the M x M loop gain L(jw):
    l_i = L_ii - L_io (I + L_oo)^-1 L_oi."""
    o = [j for j in range(loops.shape[1]) if j != i]
    if not o:
        return loops[:, 0, 0]
    l_oo = loops[:, o][:, :, o]
    l_io = loops[:, i, o][:, None, :]
    l_oi = loops[:, o, i][:, :, None]
    eye = np.eye(len(o))[None]
    return loops[:, i, i] - (l_io @ np.linalg.solve(eye + l_oo, l_oi))[:, 0, 0]


def loop_response(a: np.ndarray, b: np.ndarray, f: np.ndarray, i: int,
                  w: np.ndarray = DEFAULT_FREQUENCIES) -> np.ndarray:
    """L_i(j w) of loop i of u = -F x broken at input i (complex, shape (len(w),))."""
    others = [j for j in range(b.shape[1]) if j != i]
    a_i = a - b[:, others] @ f[others, :]
    return plant_response(a_i, b[:, i:i + 1], w)[:, :, 0] @ f[i, :]


def _crossings(values: np.ndarray) -> np.ndarray:
    """Indices k where values changes side of zero between k and k + 1 (0 counts as <= 0)."""
    return np.nonzero((values[:-1] > 0.0) != (values[1:] > 0.0))[0]


def margins_from_response(name: str, w: np.ndarray, loop: np.ndarray) -> LoopMargin:
    """Margins of a sampled loop frequency response (crossings refined by linear interpolation)."""
    mag_db = 20.0 * np.log10(np.maximum(np.abs(loop), 1e-300))
    logw = np.log(w)
    pms, lags, wcs = [], [], []
    for k in _crossings(mag_db):
        s = mag_db[k] / (mag_db[k] - mag_db[k + 1])
        wc = float(np.exp(logw[k] + s * (logw[k + 1] - logw[k])))
        lc = loop[k] + s * (loop[k + 1] - loop[k])
        phase = float(np.degrees(np.angle(lc)))  # (-180, 180]
        pms.append(180.0 - abs(phase))
        lags.append(180.0 + phase)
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
        dms = [np.radians(lag) / c for lag, c in zip(lags, wcs, strict=True)]
        dm = float(min(dms))
    else:
        pm = wc = dm = None
    return LoopMargin(name, min(gms) if gms else None, up, down, pm, wc, dm)


def loop_margins(a: np.ndarray, b: np.ndarray, f: np.ndarray, names: list[str] | tuple[str, ...],
                 w: np.ndarray = DEFAULT_FREQUENCIES) -> list[LoopMargin]:
    """Margins of every loop of u = -F x on dx/dt = A x + B u, broken one at a time at the input."""
    return [margins_from_response(name, w, loop_response(a, b, f, i, w))
            for i, name in enumerate(names)]


def margins_from_loop_gain(loops: np.ndarray, names: list[str] | tuple[str, ...],
                           w: np.ndarray = DEFAULT_FREQUENCIES) -> list[LoopMargin]:
    """Single-loop margins (one input broken, the others closed) of a sampled M x M L(jw)."""
    return [margins_from_response(name, w, broken_loop(loops, i)) for i, name in enumerate(names)]


@dataclass(frozen=True)
class DiskMargin:
    """Balanced (skew 0) disk margin with all inputs perturbed at once, each independently.

    alpha = 1 / max_w mu(S - I/2), S = (I + L)^-1, mu the structured singular value for one
    complex 1 x 1 block per input (its upper bound, SLICOT AB13MD): python-control's
    `disk_margins` and MATLAB's `diskmargin`. It guarantees stability for any simultaneous,
    independent gain change within [1/g, g] (g = (1 + alpha/2) / (1 - alpha/2)) or phase change
    within +-2 atan(alpha/2) in every input. The `unstructured_*` values use
    sigma_max(S - I/2) >= mu instead: the bound for one full complex perturbation that may
    couple the inputs, always <= the structured margin (conservative for a loop perturbed one
    input at a time).
    """

    alpha: float
    gain_margin_db: float | None     # None: alpha >= 2 (infinite)
    phase_margin_deg: float
    critical_rad_s: float
    unstructured_alpha: float
    unstructured_gain_margin_db: float | None
    unstructured_phase_margin_deg: float
    common_delay_margin_s: float | None = None  # same delay on every input (characteristic loci)

    def to_dict(self) -> dict:
        return asdict(self)


def disk_margin(a: np.ndarray, b: np.ndarray, f: np.ndarray,
                w: np.ndarray = DISK_FREQUENCIES) -> DiskMargin:
    """Multi-loop disk margin of u = -F x at the plant input of dx/dt = A x + B u."""
    return disk_margin_of(lambda ws: f[None] @ plant_response(a, b, ws), w)


def disk_gain_phase(alpha: float) -> tuple[float | None, float]:
    """Disk-based gain margin (dB, None: infinite) and phase margin (deg) of a balanced disk
    margin alpha (as python-control's `disk_margins` reports them)."""
    gm = None if alpha >= 2.0 - 1e-12 else float(20.0 * np.log10((2 + alpha) / (2 - alpha)))
    return gm, float(np.degrees(2.0 * np.arctan(alpha / 2.0)))


def balanced_sensitivity(loops: np.ndarray) -> np.ndarray:
    """S - I/2 = (I + L)^-1 - I/2 of a sampled M x M loop gain L(jw), shape (N, M, M)."""
    eye = np.eye(loops.shape[1])[None]
    return np.linalg.inv(eye + loops) - 0.5 * eye


def structured_alpha(loops: np.ndarray, above: float = np.inf) -> np.ndarray:
    """alpha(w) = 1 / mu(S - I/2) per frequency (N,), one complex 1 x 1 block per input:
    the frequency-wise disk margin of python-control's `disk_margins` (skew 0).

    Frequencies whose unstructured bound 1 / sigma_max(S - I/2) (<= alpha there) is already
    >= `above` cannot hold a smaller minimum: they get that bound instead of mu (mu costs
    ~1-10 ms a frequency)."""
    from slycot import ab13md

    m = loops.shape[1]
    blocks, kinds = np.ones(m, dtype=int), np.full(m, 2, dtype=int)
    z = balanced_sensitivity(loops)
    alpha = 1.0 / np.linalg.svd(z, compute_uv=False)[:, 0]
    for k in np.nonzero(alpha < above)[0]:
        alpha[k] = 1.0 / ab13md(z[k], blocks, kinds)[0]
    return alpha


def _local_minima(values: np.ndarray, count: int) -> list[int]:
    """Indices of the `count` smallest local minima of a sampled curve (ends included)."""
    left = np.concatenate(([np.inf], values[:-1]))
    right = np.concatenate((values[1:], [np.inf]))
    idx = np.nonzero((values <= left) & (values <= right))[0]
    return [int(i) for i in idx[np.argsort(values[idx], kind="stable")][:count]]


def refined_structured_alpha(loop_gain: Callable[[np.ndarray], np.ndarray],
                             w: np.ndarray = DISK_FREQUENCIES, refine: int = REFINE_POINTS
                             ) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies (K,) rad/s, structured alpha (K,)) of a loop gain L(jw) given as a function
    of w returning (len(w), M, M). mu costs ~1-10 ms a frequency, so alpha is found on the
    coarse grid `w`, then on `refine` points about each of its two lowest local minima and
    about the lowest minimum of the unstructured bound on DEFAULT_FREQUENCIES (a sharp
    resonance between coarse points), where it may be lower than the lowest so far
    (elsewhere alpha is only bounded)."""
    w = np.asarray(w, dtype=float)
    grids, alphas = [w], [structured_alpha(loop_gain(w))]
    step = np.log10(w[1] / w[0])
    unstructured = np.linalg.svd(balanced_sensitivity(loop_gain(DEFAULT_FREQUENCIES)),
                                 compute_uv=False)[:, 0]
    centres = [w[k] for k in _local_minima(alphas[0], 2)]
    centres.append(DEFAULT_FREQUENCIES[int(np.argmax(unstructured))])
    for centre in centres:
        grids.append(np.logspace(np.log10(centre) - step, np.log10(centre) + step, refine))
        alphas.append(structured_alpha(loop_gain(grids[-1]), above=min(map(np.min, alphas))))
    return np.concatenate(grids), np.concatenate(alphas)


def disk_margin_of(loop_gain: Callable[[np.ndarray], np.ndarray],
                   w: np.ndarray = DISK_FREQUENCIES, refine: int = REFINE_POINTS) -> DiskMargin:
    """Balanced disk margin of a loop gain L(jw) given as a function of w (rad/s) returning
    (len(w), M, M) (negative feedback): python-control's `disk_margins` on the frequencies of
    `refined_structured_alpha`; the unstructured bound and the common delay margin on
    DEFAULT_FREQUENCIES."""
    ws, al = refined_structured_alpha(loop_gain, w, refine)
    k = int(np.argmin(al))
    dense = loop_gain(DEFAULT_FREQUENCIES)
    sig = np.linalg.svd(balanced_sensitivity(dense), compute_uv=False)[:, 0]
    unstructured = float(1.0 / np.max(sig))
    gm, pm = disk_gain_phase(float(al[k]))
    ugm, upm = disk_gain_phase(unstructured)
    return DiskMargin(float(al[k]), gm, pm, float(ws[k]), unstructured, ugm, upm,
                      common_delay_margin(dense, DEFAULT_FREQUENCIES))


def common_delay_margin(loops: np.ndarray, w: np.ndarray = DEFAULT_FREQUENCIES) -> float | None:
    """Smallest delay, common to all inputs, that puts an eigenvalue locus of L(jw) e^{-jw tau}
    through -1 (characteristic loci; s). The k-th largest |lambda_k(jw)| is continuous in w, so
    its crossings of 1 are found per rank. None: no eigenvalue reaches magnitude 1."""
    crossing = common_delay_crossing(loops, w)
    return None if crossing is None else crossing[0]


def sorted_eigenvalues(loops: np.ndarray) -> np.ndarray:
    """Eigenvalues of L (..., N, M, M) per line, largest magnitude first: (..., N, M)."""
    lam = np.linalg.eigvals(loops)
    return np.take_along_axis(lam, np.argsort(-np.abs(lam), axis=-1), axis=-1)


def common_delay_crossing(loops: np.ndarray, w: np.ndarray = DEFAULT_FREQUENCIES
                          ) -> tuple[float, float] | None:
    """(tau s, w_c rad/s) of `common_delay_margin`: the delay and the frequency of the crossing
    of |lambda| = 1 that sets it; None when no eigenvalue reaches magnitude 1."""
    lam = sorted_eigenvalues(loops)                             # (N, M)
    mag = np.log(np.maximum(np.abs(lam), 1e-300))
    best = None
    for k in range(lam.shape[1]):
        for j in _crossings(mag[:, k]):
            s_ = mag[j, k] / (mag[j, k] - mag[j + 1, k])
            wc = float(np.exp(np.log(w[j]) + s_ * (np.log(w[j + 1]) - np.log(w[j]))))
            lc = lam[j, k] + s_ * (lam[j + 1, k] - lam[j, k])
            tau = (np.pi + float(np.angle(lc))) / wc
            if best is None or tau < best[0]:
                best = (tau, wc)
    return best
