"""The AirSTAR design at a T2 flight condition: trim, linearize, controllers.design.

`design_from_trim` is what the runner, the ground-process tests and `harness design` use;
`load_design` reads a design file back and refuses one for another aircraft with one line.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from controllers.design import Design, design_airstar
from controllers.errors import ControllerInputError
from harness.errors import HarnessError

AIRSTAR_ALT_FT = 800.0     # the AirSTAR flight-test condition (Section 4.8)
AIRSTAR_ALPHA_DEG = 3.0


def t2_design(alt_ft: float = AIRSTAR_ALT_FT, alpha_deg: float | None = AIRSTAR_ALPHA_DEG,
              airspeed_ft_s: float | None = None, sim=None, gamma_scale: float = 1.0,
              kappa_e: float | None = None) -> Design:
    """Trim the T2, linearize it and build the design (raises HarnessError on bad input)."""
    from harness.trim import trim

    if airspeed_ft_s is not None:
        alpha_deg = None
    return design_from_trim(trim(alt_ft, alpha_deg=alpha_deg, airspeed_ft_s=airspeed_ft_s,
                                 sim=sim), sim, gamma_scale, kappa_e)


def design_from_trim(tp, sim=None, gamma_scale: float = 1.0, kappa_e: float | None = None,
                     **design_options) -> Design:
    """The design at a harness.trim.TrimPoint, from harness.linearize (HarnessError on failure).

    design_options go to controllers.design.design_airstar (channels, ganging, weights, ...).
    """
    from harness.linearize import linearize
    from harness.sim import SENSOR_FIELDS

    if not (gamma_scale > 0.0 and math.isfinite(gamma_scale)):
        raise HarnessError(f"--gamma-scale must be > 0, got {gamma_scale}")
    if kappa_e is not None and not (kappa_e > 0.0 and math.isfinite(kappa_e)):
        raise HarnessError(f"--kappa-e must be > 0 (eqs 142-143), got {kappa_e}")
    lm = linearize(tp, sim)
    condition = {"alt_ft": float(tp.alt_ft), "alpha_deg": float(tp.alpha_deg),
                 "airspeed_ft_s": float(tp.airspeed_ft_s), "theta_deg": float(tp.theta_deg),
                 "damage_case": int(tp.damage_case)}
    try:
        design = design_airstar(np.asarray(lm.A), np.asarray(lm.B), tuple(lm.states),
                                tuple(lm.inputs), _trim_plant(tp),
                                np.asarray(tp.surfaces, dtype=float), float(tp.throttle),
                                tuple(SENSOR_FIELDS), condition, **design_options)
        if gamma_scale != 1.0:
            gam = tuple(float(g) for g in gamma_scale * design.gamma_kappa2())
            design = design.with_params(dfmrac=replace(design.dfmrac, gamma_kappa2=gam))
        if kappa_e is not None:
            design = design.with_params(dfmrac=replace(design.dfmrac, kappa12=float(kappa_e),
                                                       kappa22=float(kappa_e)))
        return design
    except ControllerInputError as exc:
        raise HarnessError(f"design at {tp.alt_ft:g} ft: {exc}") from None


def _trim_plant(tp) -> np.ndarray:
    """u v w (m/s), p q r (rad/s) at the trim point (the first 6 of harness.sim.STATE_NAMES)."""
    from harness.sim import STATE_NAMES

    x = tp.state.as_array()
    return np.array([x[STATE_NAMES.index(s)] for s in ("u", "v", "w", "p", "q", "r")])


def load_design(path: Path, aircraft: str = "gtm_t2") -> Design:
    """Read a design file; one-line HarnessError if missing, malformed or for another aircraft."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise HarnessError(f"cannot read design {path}: {exc.strerror}") from None
    try:
        return Design.from_json(text, aircraft)
    except ControllerInputError as exc:
        raise HarnessError(f"{path}: {exc}") from None
