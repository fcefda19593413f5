"""A card's environment: its random seed, the sensor-error scales and the turbulence settings.

Schema only: what the card says about the air and the sensors. The flight turns it into
sensor errors and gusts (`harness.flight.plan.compile_plan`, on the models of
`harness.aircraft.disturbances`). The named turbulence intensities are plain data of the
standard and live here, with the schema that names them: MIL-F-8785C's wind speed at 20 ft
(kt) for the low-altitude intensities, and the probability-of-exceedance curve index JSBSim's
milspec model takes for each (3 = 1e-2, 4 = 1e-3, 6 = 1e-5).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, model_validator

from harness.core.inputfiles import FORMAT_CONFIG

W20_KT = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
JSBSIM_SEVERITY = {"light": 3, "moderate": 4, "severe": 6}


class _Model(BaseModel):
    model_config = FORMAT_CONFIG


class SensorSettings(_Model):
    """Scales on NASA's T2 sensor noise and bias (1 = as estimated from flight data)."""

    noise_scale: float = Field(default=1.0, ge=0.0, le=10.0)
    bias_scale: float = Field(default=1.0, ge=0.0, le=10.0)


class TurbulenceSettings(_Model):
    """Dryden turbulence: a named intensity or W20 (kt), optional explicit sigma (ft/s).

    model ``dryden``: the harness's seeded Dryden gusts (`harness.flight.plan.FlightPlan.gusts`),
    linear gusts fed to the sim each frame; ``jsbsim``: JSBSim's own seeded milspec Dryden
    model, which also gives rotational gusts (`FlightPlan.jsbsim_turbulence`, set once per
    run).
    """

    intensity: Literal["none", "light", "moderate", "severe"] = "none"
    w20_kt: float | None = Field(default=None, gt=0.0, le=100.0)
    sigma_ft_s: float | None = Field(default=None, gt=0.0, le=50.0)
    model: Literal["dryden", "jsbsim"] = "dryden"

    @model_validator(mode="after")
    def _jsbsim_fields(self) -> TurbulenceSettings:
        if self.model == "jsbsim" and self.sigma_ft_s is not None:
            raise ValueError("sigma_ft_s is not an input of JSBSim's model (use model: dryden)")
        return self

    @property
    def enabled(self) -> bool:
        return self.intensity != "none" or self.w20_kt is not None or self.sigma_ft_s is not None

    @property
    def w20(self) -> float:
        """Wind speed at 20 ft (kt): given, or the standard's value for the intensity."""
        if self.w20_kt is not None:
            return self.w20_kt
        return W20_KT.get(self.intensity, W20_KT["light"])

    @property
    def severity(self) -> int:
        """JSBSim's exceedance-curve index: the intensity's, else from W20 (kt)."""
        if self.intensity in JSBSIM_SEVERITY:
            return JSBSIM_SEVERITY[self.intensity]
        return 3 if self.w20 <= 15.0 else (4 if self.w20 <= 30.0 else 6)


class Environment(_Model):
    """Random disturbances; every stream is seeded from `seed`."""

    seed: int = Field(ge=0, lt=2**63)
    sensors: SensorSettings = SensorSettings()
    turbulence: TurbulenceSettings = TurbulenceSettings()
