"""The control-law contract and the factories of the shipped AirSTAR laws.

Contract (`ControlLaw`), the same for the shipped laws and for a user's plug-in:

* Built by a factory ``factory(design: Design, **params) -> ControlLaw``. `design` is the
  card's `controllers.design.Design` (trim, linear model, baseline gains, reference model,
  P; SI and rad); `params` are the card controller's ``gains`` (floats or tuples of floats).
* ``update(t, y, cmd)`` is called once per frame, in frame order, period ``design.dt_s``:
  t frame time (s, k dt); y the sensor frame (n_sensor,) in ``design.sensor_fields`` order
  (SI and rad, float32 wire precision); cmd = [p_cmd, q_cmd, r_cmd] pilot rate command
  (rad/s). It returns the TOTAL deflection of each control channel ``design.channels``
  (trim + increment), rad, a finite array of shape (M,) = (len(design.channels),);
  `Design.segment_commands` maps it to the aircraft's surface segments.
* Determinism: the output depends only on the inputs since construction or the last
  ``reset()`` (no wall clock, no unseeded randomness), so a link run and its in-process
  replay agree bit for bit. All state lives in the object.
* ``reset()`` restarts it exactly: the next `update` behaves like the first after
  construction.
* ``name`` (str) names it in records; optional ``signals() -> dict[str, float]`` gives internal
  signals of the last frame for the record (``e_p e_q e_r``: reference-model error, rad/s).
* Optional ``factory.param_names`` (tuple of str): the gains it accepts, so that a card with an
  unknown gain is refused when it is loaded (otherwise the factory's signature is used).

How a law is named (cards, command line) is `harness.cards.law_names`: an entry point of the group
``airstar_harness.laws`` (the shipped laws are registered there, pointing at the factories
below) or ``module:factory``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from typing import Protocol, runtime_checkable

import numpy as np

from controllers.design import Design, DFMRACParams, MRACParams
from controllers.errors import ControllerInputError


@runtime_checkable
class ControlLaw(Protocol):
    """What the ground process hosts (see the module docstring for the contract)."""

    name: str

    def reset(self) -> None:
        """Forget all state: the next `update` behaves like the first one after construction."""

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """One frame: measurement y (n_sensor,), command cmd (3,) rad/s -> channels (M,) rad."""


LawFactory = Callable[..., ControlLaw]


def _bad_params(name: str, exc: TypeError) -> ControllerInputError:
    return ControllerInputError(f"bad parameters for law {name!r}: {exc}")


def baseline(design: Design) -> ControlLaw:
    """Robust-servomechanism LQR-PI (eq 2); no parameters."""
    from controllers.baseline import BaselineLaw

    return BaselineLaw(design)


def mrac(design: Design, **params: float) -> ControlLaw:
    """Baseline + MRAC (eq 7 with eqs 10, 33, 36); `params`: fields of `MRACParams`."""
    from controllers.adaptive import MRACLaw

    try:
        return MRACLaw(design, replace(design.mrac, **params))
    except TypeError as exc:
        raise _bad_params("mrac", exc) from None


def dfmrac_alr(design: Design, **params: float) -> ControlLaw:
    """Baseline + DF-MRAC with ALR (eqs 151-155); `params`: fields of `DFMRACParams`."""
    from controllers.adaptive import DFMRACLaw

    try:
        return DFMRACLaw(design, replace(design.dfmrac, **params), name="dfmrac_alr")
    except TypeError as exc:
        raise _bad_params("dfmrac_alr", exc) from None


def dfmrac(design: Design, **params: float) -> ControlLaw:
    """DF-MRAC without ALR: `dfmrac_alr` with kappa_m = 0 (eqs 151-155 with eq 76)."""
    from controllers.adaptive import DFMRACLaw

    try:
        return DFMRACLaw(design, replace(design.dfmrac, **params, kappa_m=0.0), name="dfmrac")
    except TypeError as exc:
        raise _bad_params("dfmrac", exc) from None


#: The shipped laws by name (the entry points of pyproject.toml point at these factories).
SHIPPED: dict[str, LawFactory] = {
    "baseline": baseline, "dfmrac_alr": dfmrac_alr, "dfmrac": dfmrac, "mrac": mrac,
}
LAW_NAMES = tuple(SHIPPED)
ALIASES = {"adaptive": "dfmrac_alr"}
# The parameter names a factory accepts, as its `param_names` (card `gains` are checked
# against them when the card is loaded; a factory without it is checked by its signature).
baseline.param_names = ()
mrac.param_names = tuple(f.name for f in fields(MRACParams))
dfmrac_alr.param_names = tuple(f.name for f in fields(DFMRACParams))
dfmrac.param_names = tuple(f.name for f in fields(DFMRACParams) if f.name != "kappa_m")


def make_law(name: str, design: Design, **params) -> ControlLaw:
    """Build a shipped law by name (`SHIPPED`, `ALIASES`); `params` override fields of its
    parameter set, e.g. make_law("mrac", d, gamma=100.0). Plug-ins: `harness.cards.law_names`."""
    key = ALIASES.get(name, name)
    factory = SHIPPED.get(key)
    if factory is None:
        known = ", ".join(LAW_NAMES + tuple(ALIASES))
        raise ControllerInputError(f"unknown control law {name!r}; known laws: {known}")
    try:
        return factory(design, **params)
    except TypeError as exc:
        raise _bad_params(name, exc) from None


def check_gains(name: str, dt_s: float, **params) -> None:
    """Check overrides `params` of law `name`'s parameter set against the law's own conditions
    without a design, by building the law's weight and gain updates on them (eqs 77, 78, 111,
    127, 142-143, 153 for DF-MRAC; eqs 7, 10, 33 for MRAC; each delay a whole number >= 1 of
    frames of dt_s). ControllerInputError naming the first condition violated."""
    from controllers.channel_sets import AIRSTAR_CHANNELS
    from controllers.design import DFMRACParams, MRACParams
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
