"""The control-law contract and the registry of the AirSTAR laws.

A law is built from a `Design` and called once per frame (period design.dt_s) with the frame time
t (s), the measurement y (the sensor frame as an array, SI and rad, order design.sensor_fields)
and the pilot command cmd = [p_cmd, q_cmd, r_cmd] (rad/s). It returns the TOTAL deflection of
each control channel (trim + increment), rad, shape (M,); `Design.segment_commands` maps that to
the aircraft's surface segments. All state lives inside the law; `reset()` restarts it exactly.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol, runtime_checkable

import numpy as np

from controllers.design import Design
from controllers.errors import ControllerInputError


@runtime_checkable
class ControlLaw(Protocol):
    """What the ground process hosts."""

    name: str

    def reset(self) -> None:
        """Forget all state: the next `update` behaves like the first one after construction."""

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """One frame: measurement y (n_sensor,), command cmd (3,) rad/s -> channels (M,) rad."""


LAW_NAMES = ("baseline", "dfmrac_alr", "dfmrac", "mrac")
ALIASES = {"adaptive": "dfmrac_alr"}


def make_law(name: str, design: Design, **params) -> ControlLaw:
    """Build a law by name; `params` override fields of the design's parameter set for that law
    (DFMRACParams for dfmrac*, MRACParams for mrac), e.g. make_law("mrac", d, gamma=100.0)."""
    from controllers.adaptive import DFMRACLaw, MRACLaw
    from controllers.baseline import BaselineLaw

    key = ALIASES.get(name, name)
    if key not in LAW_NAMES:
        known = ", ".join(LAW_NAMES + tuple(ALIASES))
        raise ControllerInputError(f"unknown control law {name!r}; known laws: {known}")
    try:
        if key == "baseline":
            if params:
                raise TypeError(f"the baseline law takes no parameters, got {sorted(params)}")
            return BaselineLaw(design)
        if key == "mrac":
            return MRACLaw(design, replace(design.mrac, **params))
        dp = replace(design.dfmrac, **params)
        if key == "dfmrac":
            dp = replace(dp, kappa_m=0.0)
        return DFMRACLaw(design, dp, name=key)
    except TypeError as exc:
        raise ControllerInputError(f"bad parameters for law {name!r}: {exc}") from None


def check_gains(name: str, dt_s: float, **params) -> None:
    """Check overrides `params` of law `name`'s parameter set against the law's own conditions
    without a design, by building the law's weight and gain updates on them (eqs 77, 78, 111,
    127, 142-143, 153 for DF-MRAC; eqs 7, 10, 33 for MRAC; each delay a whole number >= 1 of
    frames of dt_s). ControllerInputError naming the first condition violated."""
    from controllers.design import AIRSTAR_CHANNELS, DFMRACParams, MRACParams
    from controllers.dfmrac import DerivativeFreeGain, DerivativeFreeWeights
    from controllers.mrac import GradientWeights

    key = ALIASES.get(name, name)
    if key not in ("mrac", "dfmrac", "dfmrac_alr") or not params:
        return
    m = len(AIRSTAR_CHANNELS)
    try:
        if key == "mrac":
            mp = replace(MRACParams(), **params)
            GradientWeights(1, m, mp.gamma, dt_s, mp.sigma, mp.e_sigma, mp.k_grad)
            return
        dp = replace(DFMRACParams(), **params)
        kappa_m = 0.0 if key == "dfmrac" else dp.kappa_m
        DerivativeFreeWeights(1, m, dp.omega1, dp.gamma_kappa2 or 1.0, dp.tau_s, dt_s, kappa_m)
        DerivativeFreeGain(1, 3, dp.xi21, dp.kappa22, dp.tau2e_s, dt_s, "Xi_21")
        DerivativeFreeGain(1, 3, dp.xi11, dp.kappa12, dp.tau1e_s, dt_s, "Xi_11")
    except TypeError as exc:
        raise ControllerInputError(f"bad parameters for law {name!r}: {exc}") from None
