"""Stability margins from a loop broken at the plant input and identified in flight.

The OMS r is added to the law's output v at the plant input: u = v + r, v = -L u (negative
feedback, L the M x M return ratio at the plant input). The identified response from r to u is
the input sensitivity S = (I + L)^-1, so L = S^-1 - I (UMN OpenFlightAnalysis,
Examples/ThorRtsm.py: "LiEstNom = -I + inv(Teb)"; Grauer, NTRS 20160007738). Loop i with the
others closed: [S]_ii = 1 / (1 + l_i), so l_i = 1 / [S]_ii - 1 (the single-loop return ratio
`controllers.margins.broken_loop` computes from L). On these sampled responses, the same
margin definitions as the model's (controllers/margins.py): gain, phase and delay margins of
each l_i; the common delay margin of all inputs at once (characteristic loci of L: the smallest
tau with det(I + L(jw) e^{-jw tau}) = 0); the balanced disk margin alpha = 1 / max_w mu(S - I/2)
with mu for one complex 1 x 1 block per input (SLICOT AB13MD's upper bound, as python-control's
`disk_margins`; exact for up to three blocks, Doyle, IEE Proc. D 129(6), 1982). All of them over
the identified frequencies only: a crossing outside the band is not seen, and a minimum of alpha
between two frequencies is missed (the identified alpha can only be >= the sampled truth's).

Uncertainty: each margin's standard deviation over `draws` seeded Monte-Carlo draws of S, each
entry perturbed by a circular complex Gaussian of its standard deviation sigma_S from
`frequency_response` (sigma_S = |S| sqrt(1 - gamma^2) / gamma, the coherence form, Bendat and
Piersol 2010 Ch. 9), entries independent (a Monte-Carlo propagation of the response's random
error: JCGM 101:2008, "Propagation of distributions using a Monte Carlo method").

The draws are centred on the estimate, so they keep its crossing of |lambda| = 1; where an
eigenvalue's magnitude stays near 1 over a band of lines, the crossing can lie anywhere in it
and the standard deviation does not say so. The floor of the common delay margin is the
smallest (pi + arg lambda_k) / w over the estimate's margin and every line where some
|lambda_k| is within `CROSSING_SIGMAS` standard deviations (over the draws) of 1: the smallest
delay that a crossing the data allow would give, with that crossing's frequency.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import ResponseEstimate
from controllers.margins import (
    LoopMargin,
    balanced_sensitivity,
    common_delay_crossing,
    disk_gain_phase,
    margins_from_response,
    sorted_eigenvalues,
)

if TYPE_CHECKING:  # python-control is imported where it is used
    import control

DRAWS = 200   # Monte-Carlo draws of the identified sensitivity for the margins' uncertainty
CROSSING_SIGMAS = 2.0   # |lambda| this many sigmas from 1 or nearer: a crossing may be there


@dataclass(frozen=True)
class MarginStd:
    """Standard deviations of one loop's margins over the draws (None: fewer than half the draws
    had the margin)."""

    gain_margin_db: float | None
    phase_margin_deg: float | None
    delay_margin_s: float | None


@dataclass(frozen=True)
class IdentifiedMargins:
    """Margins of an identified plant-input loop, each with its standard deviation."""

    loops: tuple[LoopMargin, ...]            # loop-at-a-time, the others closed
    loop_std: tuple[MarginStd, ...]
    common_delay_margin_s: float | None      # one delay on every input at once
    common_delay_margin_std_s: float | None
    disk_alpha: float                        # balanced disk margin, all inputs at once
    disk_alpha_std: float
    disk_gain_margin_db: float | None        # None: infinite (alpha >= 2)
    disk_phase_margin_deg: float
    disk_critical_rad_s: float
    frequencies_rad_s: np.ndarray            # (K,)
    return_ratio: np.ndarray                 # (K, M, M) L at the plant input
    loop_names: tuple[str, ...]
    common_delay_margin_floor_s: float | None = None   # the smallest delay the data allow (s)
    floor_crossing_hz: float | None = None             # where the crossing that gives it is

    def return_ratio_frd(self) -> control.FrequencyResponseData:
        """L(jw) at the plant input as python-control FrequencyResponseData."""
        import control  # here: with SciPy's signal and stats it takes about 1 s to import

        names = list(self.loop_names)
        return control.frd(np.transpose(self.return_ratio, (1, 2, 0)), self.frequencies_rad_s,
                           inputs=names, outputs=names)

    def loop_frd(self, i: int) -> control.FrequencyResponseData:
        """l_i(jw) of loop i with the others closed (SISO FrequencyResponseData)."""
        import control  # here: with SciPy's signal and stats it takes about 1 s to import

        return control.frd(single_loops(self.return_ratio)[:, i], self.frequencies_rad_s,
                           inputs=[self.loop_names[i]], outputs=[self.loop_names[i]])


def return_ratio(sensitivity: np.ndarray) -> np.ndarray:
    """L = S^-1 - I from the input sensitivity S (K, M, M)."""
    eye = np.eye(sensitivity.shape[1])[None]
    return np.linalg.inv(sensitivity) - eye


def single_loops(loops: np.ndarray) -> np.ndarray:
    """l_i = 1 / [(I + L)^-1]_ii - 1 for every i: (K, M)."""
    s = np.linalg.inv(np.eye(loops.shape[1])[None] + loops)
    return 1.0 / np.diagonal(s, axis1=1, axis2=2) - 1.0


def disk_alpha(loops: np.ndarray) -> tuple[float, int]:
    """(min_w 1 / mu(S - I/2), index of that w), one complex 1 x 1 block per input. mu only
    where the unstructured bound 1 / sigma_max (<= alpha) is below the lowest alpha so far."""
    from slycot import ab13md

    m = loops.shape[1]
    blocks, kinds = np.ones(m, dtype=int), np.full(m, 2, dtype=int)
    z = balanced_sensitivity(loops)
    bound = 1.0 / np.linalg.svd(z, compute_uv=False)[:, 0]
    best, where = np.inf, 0
    for k in np.argsort(bound, kind="stable"):
        if bound[k] >= best:
            break
        alpha = bound[k] if m == 1 else 1.0 / ab13md(z[k], blocks, kinds)[0]
        if alpha < best:
            best, where = float(alpha), int(k)
    return best, where


def delay_margin_floor(loops: np.ndarray, w: np.ndarray, drawn: np.ndarray,
                       estimate: float | None, estimate_hz: float | None = None
                       ) -> tuple[float | None, float | None]:
    """(floor s, the frequency Hz of the crossing that gives it) of the common delay margin
    (module docstring): L (K, M, M) at w (K,) rad/s, its Monte-Carlo draws `drawn`
    (D, K, M, M), the estimate's margin (s) and crossing frequency (Hz)."""
    lam = sorted_eigenvalues(loops)                                  # (K, M)
    sd = (np.std(np.abs(sorted_eigenvalues(drawn)), axis=0) if len(drawn)
          else np.zeros(lam.shape))                                    # (K, M)
    near = np.abs(np.abs(lam) - 1.0) <= CROSSING_SIGMAS * sd
    taus = (np.pi + np.angle(lam)) / w[:, None]
    candidates = [(float(t), float(w[k] / (2 * np.pi)))
                  for k, t in zip(np.nonzero(near)[0], taus[near], strict=True)]
    if estimate is not None:
        candidates.append((estimate, estimate_hz))
    return min(candidates, key=lambda c: c[0]) if candidates else (None, None)


def _all_margins(w: np.ndarray, sensitivity: np.ndarray, names: tuple[str, ...]
                 ) -> tuple[list[LoopMargin], float | None, float, int, np.ndarray,
                            float | None]:
    """(per-loop margins, common delay margin s, disk alpha, its line, L, the common delay
    margin's crossing rad/s)."""
    loops = return_ratio(sensitivity)
    singles = single_loops(loops)
    per_loop = [margins_from_response(n, w, singles[:, i]) for i, n in enumerate(names)]
    alpha, k = disk_alpha(loops)
    crossing = common_delay_crossing(loops, w)
    tau, wc = (None, None) if crossing is None else crossing
    return per_loop, tau, alpha, k, loops, wc


def _std(values: list[float | None]) -> float | None:
    got = [v for v in values if v is not None]
    return float(np.std(got)) if len(got) >= len(values) / 2 else None


def plant_input_margins(estimate: ResponseEstimate, draws: int = DRAWS, seed: int = 0
                        ) -> IdentifiedMargins:
    """Margins from the identified response of the plant input u to the OMS r added there
    (square: one injected channel per plant input), with Monte-Carlo standard deviations."""
    s = estimate.response
    if s.shape[1] != s.shape[2]:
        raise IdentificationInputError(f"the plant-input response must be square, not "
                                       f"{s.shape[1]} x {s.shape[2]}")
    if np.any(np.abs(np.linalg.det(s)) < 1e-12):
        raise IdentificationInputError("the identified plant-input response is singular at an "
                                       "excited frequency")
    w, names = estimate.frequencies_rad_s, estimate.input_names
    per_loop, cdm, alpha, k, loops, wc = _all_margins(w, s, names)
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(draws):
        noise = (rng.standard_normal(s.shape) + 1j * rng.standard_normal(s.shape)) / np.sqrt(2)
        samples.append(_all_margins(w, s + estimate.std * noise, names))
    loop_std = tuple(
        MarginStd(_std([d[0][i].gain_margin_db for d in samples]),
                  _std([d[0][i].phase_margin_deg for d in samples]),
                  _std([d[0][i].delay_margin_s for d in samples]))
        for i in range(len(names)))
    gm, pm = disk_gain_phase(alpha)
    floor, floor_hz = delay_margin_floor(loops, w, np.array([d[4] for d in samples]), cdm,
                                         None if wc is None else wc / (2 * np.pi))
    return IdentifiedMargins(tuple(per_loop), loop_std, cdm, _std([d[1] for d in samples]),
                             alpha, float(np.std([d[2] for d in samples])), gm, pm, float(w[k]),
                             w, loops, tuple(names), floor, floor_hz)
