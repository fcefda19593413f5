"""Linear analysis of the adaptive laws about trim: what the adaptive element adds to the loop
at the plant input, and the margins that remain (no JSBSim: design data only)."""

from __future__ import annotations

import numpy as np

from controllers.delay import delay_frames
from controllers.design import Design, DFMRACParams, MRACParams
from controllers.margins import (
    DEFAULT_FREQUENCIES,
    disk_margin_from_loop_gain,
    margins_from_loop_gain,
    plant_response,
)


def adaptive_feedback_response(design: Design, law: str, w: np.ndarray,
                               params: DFMRACParams | MRACParams | None = None) -> np.ndarray:
    """First-order (frozen) linearization of an adaptive element about trim: u_ad = K(jw) e, SI.

    About x = 0 only the bias element of beta contributes to first order in e (the sigmoid
    rows give u_ad terms of order beta_i(x)^2 e, the K_1e/K_2e terms x e^T and r e^T, and the
    e-modification ||e|| W):
    * DF-MRAC (eq 153, bias row): W_0(t) = Omega_1 W_0(t - tau) + e^T P B Gamma, so
      K(s) = Gamma B_bar^T P D_x / (c (1 - Omega_1 e^{-tau s})) - a delayed-memory error gain;
    * MRAC (eq 7, bias row, continuous-time limit): K(s) = gamma B_bar^T P D_x / (c s).
    Shape (len(w), M, n). The ALR term does not act on the bias row, so it does not appear.
    """
    d_x, b_bar, _ = design.adaptive_frame()
    c = design.adaptive_channel_scale
    base = (b_bar.T @ design.p) * d_x[None, :] / c            # (M, n): per unit gain
    s = 1j * np.asarray(w, dtype=float)
    if law in ("dfmrac", "dfmrac_alr", "adaptive"):
        p = params or design.dfmrac
        gam = np.asarray(p.gamma_kappa2 or design.gamma_kappa2(), dtype=float)
        tau = delay_frames(p.tau_s, design.dt_s) * design.dt_s
        filt = 1.0 / (1.0 - p.omega1 * np.exp(-tau * s))
        return filt[:, None, None] * (gam[:, None] * base)[None]
    if law == "mrac":
        p = params or design.mrac
        return (1.0 / s)[:, None, None] * (p.gamma * base)[None]
    raise ValueError(f"no linearization for law {law!r}")


def adaptive_loop_margins(design: Design, law: str, w: np.ndarray | None = None,
                          params: DFMRACParams | MRACParams | None = None) -> dict:
    """Margins at the plant input of baseline + frozen adaptive element (see above):
    L(jw) = (G K1 + K(jw)) (jw I - A)^-1 B. Returns {"channels": [...], "axes": disk margin}."""
    w = DEFAULT_FREQUENCIES if w is None else w
    plant = plant_response(design.a, design.b, w)                    # (N, n, M)
    gain = (design.allocation @ design.k1)[None] + adaptive_feedback_response(design, law, w,
                                                                             params)
    loops = gain @ plant                                             # (N, M, M)
    return {"channels": margins_from_loop_gain(loops, design.channels, w),
            "disk": disk_margin_from_loop_gain(loops, w)}
