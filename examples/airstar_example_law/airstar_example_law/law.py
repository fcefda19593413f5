"""An LQR-PI rate controller written from the design data alone, with an optional extra roll
damper: a small law that shows everything the harness's `ControlLaw` contract asks for.

The harness calls ``make_law(design, **params)`` once per run (`design` is a
`controllers.design.Design`: SI units and radians; `params` are the card controller's
``gains``), then ``update(t, y, cmd)`` once per frame of ``design.dt_s`` seconds, in order, and
``reset()`` when a new session starts. ``update`` returns the total deflection of each control
channel ``design.channels`` in rad, shape (M,), finite.

The law (seed eq 2 through the allocation G, with the integral action of eq 146):
    x = [u v w p q r] - trim  (m/s, rad/s),   x_I(k+1) = x_I(k) + dt (cmd - [p q r])
    u_n = K2 cmd - K1 [x, x_I]                                            (eq 2)
    channels = trim_channels + G u_n + G [roll_damping * (cmd_p - p), 0, 0]
With roll_damping = 0 it is the harness's own baseline law, computed independently.
"""

from __future__ import annotations

import math

import numpy as np

PLANT_STATES = ("u", "v", "w", "p", "q", "r")


class ExampleLQRPI:
    """LQR-PI (eq 2) from the design's K1 (3, 9), K2 (3, 3), allocation G (M, 3) and trim."""

    name = "example_lqr_pi"

    def __init__(self, design, roll_damping: float = 0.0) -> None:
        if not math.isfinite(roll_damping) or roll_damping < 0.0:
            raise ValueError(f"roll_damping must be finite and >= 0, got {roll_damping}")
        self.roll_damping = float(roll_damping)
        self.dt = float(design.dt_s)
        self.index = np.array([design.sensor_fields.index(f) for f in PLANT_STATES])
        self.trim_plant = np.asarray(design.trim_plant, dtype=float)
        self.trim_channels = np.asarray(design.trim_channels, dtype=float)
        self.k1 = np.asarray(design.k1, dtype=float)             # (3, 9)
        self.k2 = np.asarray(design.k2, dtype=float)             # (3, 3)
        self.g = np.asarray(design.allocation, dtype=float)      # (M, 3)
        self.reset()

    def reset(self) -> None:
        self.x_int = np.zeros(3)                                 # integrators of eq 146

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        x_plant = np.asarray(y, dtype=float)[self.index] - self.trim_plant
        cmd = np.asarray(cmd, dtype=float)
        x = np.concatenate([x_plant, self.x_int])
        u_n = self.k2 @ cmd - self.k1 @ x                        # eq 2
        u_n[0] += self.roll_damping * (cmd[0] - x_plant[3])      # the extra roll damper
        self.x_int = self.x_int + self.dt * (cmd - x_plant[3:6])  # eq 146, forward Euler
        return self.trim_channels + self.g @ u_n

    def signals(self) -> dict[str, float]:
        """Optional: internal signals recorded with the run (here the integrator states)."""
        return {"x_int_p": float(self.x_int[0]), "x_int_q": float(self.x_int[1]),
                "x_int_r": float(self.x_int[2])}


def make_law(design, roll_damping: float = 0.0) -> ExampleLQRPI:
    """The factory the entry point names: ``make_law(design, **gains) -> law``."""
    return ExampleLQRPI(design, roll_damping)
