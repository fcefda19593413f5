"""Linear analysis of the adaptive laws about trim: what the adaptive element adds to the loop
at the plant input, the margins that remain, and the `flight` gain set chosen from them (no
JSBSim: design data only). Loops include the vehicle's own dynamics (`Design.loop`:
actuators, AirSTAR's inherent delays and anti-aliasing filter)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from controllers.adaptive import airstar_basis
from controllers.delay import delay_frames
from controllers.design import Design, DFMRACParams, MRACParams
from controllers.margins import (
    DEFAULT_FREQUENCIES,
    common_delay_margin,
    disk_margin_of,
    margins_from_loop_gain,
    plant_response,
)
from controllers.reference_model import reference_model_zoh


@dataclass(frozen=True)
class Excursion:
    """A frozen operating point of the adaptive element: x_bar (n,) in its own units (D_x x)
    and the rate command r (3,) rad/s. The default (zero) is trim."""

    x_bar: np.ndarray
    r: np.ndarray


def adaptive_feedback_response(design: Design, law: str, w: np.ndarray,
                               params: DFMRACParams | MRACParams | None = None,
                               at: Excursion | None = None) -> np.ndarray:
    """First-order (frozen) linearization of an adaptive element: u_ad = K(jw) e, SI.

    About trim only the bias element of beta contributes to first order in e (the sigmoid
    rows give u_ad terms of order beta_i(x)^2 e, the K_1e/K_2e terms x e^T and r e^T, and the
    e-modification ||e|| W):
    * DF-MRAC (eq 153, bias row): W_0(t) = Omega_1 W_0(t - tau) + e^T P B Gamma, so
      K(s) = Gamma B_bar^T P D_x / (c (1 - Omega_1 e^{-tau s})) - a delayed-memory error gain;
    * MRAC (eq 7, bias row, continuous-time limit): K(s) = gamma B_bar^T P D_x / (c s).
    At a frozen excursion `at` (x_bar, r held), DF-MRAC's error gain is that of every row:
    Gamma beta^T beta B_bar^T P D_x / c through the memory of eq 153, plus eqs 154-155's
    G (kappa_12 x_bar^T x_bar + kappa_22 r^T r) G_bar^T B_bar^T P D_x through theirs
    (1 / (1 - Xi e^{-tau_e s})), since u_ad holds G (K_1e^T x_bar + K_2e^T r) (eq 152).
    Shape (len(w), M, n). ALR only divides W by 1 + kappa_m beta_x^2 Gamma (less gain); it
    is left out, which errs on the safe side.
    """
    d_x, b_bar, g_bar = design.adaptive_frame()
    c = design.adaptive_channel_scale
    base = (b_bar.T @ design.p) * d_x[None, :] / c            # (M, n): per unit gain
    s = 1j * np.asarray(w, dtype=float)
    if law in ("dfmrac", "dfmrac_alr", "adaptive"):
        p = params or design.dfmrac
        gam = np.asarray(p.gamma_kappa2 or design.gamma_kappa2(), dtype=float)
        tau = delay_frames(p.tau_s, design.dt_s) * design.dt_s
        filt = 1.0 / (1.0 - p.omega1 * np.exp(-tau * s))
        if at is None:
            return filt[:, None, None] * (gam[:, None] * base)[None]
        beta = airstar_basis(len(d_x)).evaluate(np.asarray(at.x_bar, dtype=float))
        out = filt[:, None, None] * (float(beta @ beta) * gam[:, None] * base)[None]
        for kappa, xi, tau_e, z in ((p.kappa12, p.xi11, p.tau1e_s, at.x_bar),
                                    (p.kappa22, p.xi21, p.tau2e_s, at.r)):
            tau_e = delay_frames(tau_e, design.dt_s) * design.dt_s
            k_gain = kappa * float(np.dot(z, z)) * (design.allocation @ g_bar.T) @ base * c
            out = out + (1.0 / (1.0 - xi * np.exp(-tau_e * s)))[:, None, None] * k_gain[None]
        return out
    if law == "mrac":
        p = params or design.mrac
        return (1.0 / s)[:, None, None] * (p.gamma * base)[None]
    raise ValueError(f"no linearization for law {law!r}")


def adaptive_loop_gain(design: Design, law: str, w: np.ndarray,
                       params: DFMRACParams | MRACParams | None = None,
                       plant: np.ndarray | None = None) -> np.ndarray:
    """L(jw) = loop(jw) (G K1 + K(jw)) (jw I - A)^-1 B of baseline + frozen adaptive element
    at the plant input, with the vehicle's loop dynamics (`Design.loop`), (len(w), M, M).
    `plant` (len(w), n, M): another airframe's response at w in place of (jw I - A)^-1 B (a
    faulted one); the law, K(jw) included, stays the design's."""
    plant = plant_response(design.a, design.b, w) if plant is None else plant  # (N, n, M)
    gain = (design.allocation @ design.k1)[None] + adaptive_feedback_response(design, law, w,
                                                                             params)
    return design.loop.response(w)[:, None, None] * (gain @ plant)


def adaptive_loop_margins(design: Design, law: str, w: np.ndarray | None = None,
                          params: DFMRACParams | MRACParams | None = None) -> dict:
    """Margins at the plant input of baseline + frozen adaptive element (`adaptive_loop_gain`).
    Returns {"channels": [...], "disk": disk margin}."""
    w = DEFAULT_FREQUENCIES if w is None else w
    loops = adaptive_loop_gain(design, law, w, params)
    return {"channels": margins_from_loop_gain(loops, design.channels, w),
            "disk": disk_margin_of(lambda ws: adaptive_loop_gain(design, law, ws, params))}


def baseline_loop_gain(design: Design, w: np.ndarray = DEFAULT_FREQUENCIES,
                       plant: np.ndarray | None = None) -> np.ndarray:
    """L(jw) (N, M, M) of the baseline at the plant input, with the vehicle's loop dynamics;
    `plant` (N, n, M) as in `adaptive_loop_gain`."""
    plant = plant_response(design.a, design.b, w) if plant is None else plant
    return design.loop.response(w)[:, None, None] * ((design.allocation @ design.k1)[None]
                                                     @ plant)


# The seed's claim for the AirSTAR flight tests (4.8.3): DF-MRAC + ALR keeps the baseline's
# time-delay margin; the flight gain set keeps at least this fraction of it.
KEPT_MARGIN_FRACTION = 0.9
# The frozen linear analysis overestimates what the DF-MRAC element leaves flown: the flight
# set must keep the margin with its learning rates 4x (12 dB) larger than flown (measured,
# see flight_gain_set).
LEARNING_RATE_MARGIN = 4.0
# The rule's frequency grid (rad/s): 160 points a decade over the band where loops cross.
RULE_FREQUENCIES = np.logspace(-2.0, 3.0, 801)
# The pilot inputs of the seed's AirSTAR cards (Section 4.8): (axis, amplitude deg/s, half
# width s) of the roll and pitch rate doublets.
AIRSTAR_DOUBLETS = ((0, 20.0, 1.5), (1, 10.0, 1.0))


def design_excursion(design: Design, doublets=AIRSTAR_DOUBLETS) -> Excursion:
    """The envelope of the AirSTAR maneuvers in the adaptive element's units: per state, the
    peak |D_x x_m| of the reference model's response to each doublet (all at once), and the
    doublets' peak commands (rad/s)."""
    n = design.a_m.shape[0]
    phi_m, gam_m = reference_model_zoh(design.a_m, design.b_m, design.dt_s)
    peak, r_peak = np.zeros(n), np.zeros(3)
    for axis, amp_deg_s, half_s in doublets:
        amp = np.radians(amp_deg_s)
        r_peak[axis] = max(r_peak[axis], amp)
        x = np.zeros(n)
        for k in range(int(round((2.0 * half_s + 5.0) / design.dt_s))):
            t = k * design.dt_s
            r = np.zeros(3)
            r[axis] = amp if t < half_s else (-amp if t < 2.0 * half_s else 0.0)
            x = phi_m @ x + gam_m @ r
            peak = np.maximum(peak, np.abs(design.adaptive_state_scale * x))
    return Excursion(peak, r_peak)


def adaptive_margin(design: Design, params: DFMRACParams | None = None,
                    at: Excursion | None = None,
                    w: np.ndarray = DEFAULT_FREQUENCIES) -> float | None:
    """Common input delay margin (s) of baseline + frozen DF-MRAC element at `at`, with the
    vehicle's loop dynamics (None: infinite)."""
    plant = design.loop.response(w)[:, None, None] * plant_response(design.a, design.b, w)
    gain = (design.allocation @ design.k1)[None] + adaptive_feedback_response(
        design, "dfmrac_alr", w, params, at)
    return common_delay_margin(gain @ plant, w)


def scaled(params: DFMRACParams, c: float, gamma: np.ndarray) -> DFMRACParams:
    """`params` with Gamma_kappa2 = c gamma, kappa_12 and kappa_22 times c."""
    return replace(params, gamma_kappa2=tuple(float(g) for g in c * gamma),
                   kappa12=c * params.kappa12, kappa22=c * params.kappa22)


def flight_gain_set(design: Design, fraction: float = KEPT_MARGIN_FRACTION,
                    seed: DFMRACParams | None = None,
                    rate_margin: float = LEARNING_RATE_MARGIN) -> DFMRACParams:
    """The `flight` gain set: the seed's Section 4.7 set with its learning rates scaled by c.

    Rule (applied once per flight condition, from design data only): Gamma_kappa2, kappa_12
    and kappa_22 are the seed's times one c (the seed's ratios between the axes' Gamma,
    elevator 10, aileron 1, rudder 10, and between the laws, stay), c the largest in
    [1e-5, 1] for which baseline + DF-MRAC's frozen error feedback at the envelope of the
    AirSTAR maneuvers (`design_excursion`, `adaptive_feedback_response`: every basis row and
    the K_1e/K_2e gains of eqs 154-155), with the vehicle's loop dynamics and the learning
    rates `rate_margin` x c, keeps a common input delay margin of at least `fraction` x the
    baseline's. The learning-rate margin `rate_margin` is measured, not assumed: the frozen
    analysis is optimistic for the adaptive loop (the flown probes that set it:
    docs/guide/test-article.md, "How the flight gain set was found"). Omega_1, tau, Xi and
    kappa_m stay the seed's (ALR only divides W by 1 + kappa_m beta_x^2 Gamma: less gain, the
    safe side).
    Units: the design's (controllers.design, u v w per unit of trim airspeed), which keep the
    sigmoids and the K_1e regressor in their linear range in turbulence and drift.
    The envelope and not trim: the K_1e/K_2e gains act through |x_bar|^2, which only the
    envelope counts (an about-trim rule departed the T2; same page). Bisection on log c
    to 1 % (on `RULE_FREQUENCIES`).
    """
    seed = seed or DFMRACParams()
    gamma = replace(design, dfmrac=seed).gamma_kappa2()
    at = design_excursion(design)
    w = RULE_FREQUENCIES
    plant = design.loop.response(w)[:, None, None] * plant_response(design.a, design.b, w)
    nominal = (design.allocation @ design.k1)[None] @ plant
    # the frozen element is linear in c (every term scales with Gamma or kappa): one response
    unit = adaptive_feedback_response(design, "dfmrac_alr", w,
                                      scaled(seed, rate_margin, gamma), at) @ plant
    required = fraction * (common_delay_margin(nominal, w) or np.inf)

    def ok(c: float) -> bool:
        m = common_delay_margin(nominal + c * unit, w)
        return m is None or m >= required

    lo, hi = np.log(1e-5), 0.0
    if ok(1.0):
        lo = hi
    while hi - lo > 0.01:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(float(np.exp(mid))) else (lo, mid)
    return scaled(seed, float(np.exp(lo)), gamma)
