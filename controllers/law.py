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
