"""A hand-built small-transport linear model with the T2's state/input names (test fixture only).

Rough dimensional derivatives for a ~26 kg aircraft at ~45 m/s (not the T2's; the real design
tests use harness.linearize). States u v w p q r phi theta psi h; inputs the 16 segments + throttle.
"""

from __future__ import annotations

import numpy as np

STATES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "h")
SEGMENTS = ("elevator_lo", "elevator_li", "elevator_ri", "elevator_ro", "aileron_l", "aileron_r",
            "rudder_u", "rudder_l", "spoiler_ib_l", "spoiler_ob_l", "spoiler_ib_r", "spoiler_ob_r",
            "flap_lo", "flap_li", "flap_ri", "flap_ro")
INPUTS = SEGMENTS + ("throttle",)
SENSOR_FIELDS = ("t", "p", "q", "r", "alpha", "beta", "V", "u", "v", "w", "phi", "theta", "psi",
                 "ax", "ay", "az", "h")
U0, W0, G0 = 45.0, 2.36, 9.81


A_ENTRIES = {
    ("u", "u"): -0.05, ("u", "w"): 0.2, ("u", "q"): -W0, ("u", "theta"): -G0,
    ("w", "u"): -0.4, ("w", "w"): -4.0, ("w", "q"): U0, ("w", "theta"): -0.5,
    ("q", "u"): 0.01, ("q", "w"): -0.9, ("q", "q"): -5.0,
    ("v", "v"): -0.5, ("v", "p"): W0, ("v", "r"): -U0, ("v", "phi"): G0,
    ("p", "v"): -0.8, ("p", "p"): -12.0, ("p", "r"): 2.0,
    ("r", "v"): 0.3, ("r", "p"): -0.5, ("r", "r"): -1.5,
    ("phi", "p"): 1.0, ("phi", "r"): 0.05, ("theta", "q"): 1.0, ("psi", "r"): 1.0,
    ("h", "w"): -1.0, ("h", "theta"): U0,
}
B_ENTRIES = {
    ("p", "aileron_l"): 40.0, ("r", "aileron_l"): -2.0,
    ("p", "aileron_r"): -40.0, ("r", "aileron_r"): 2.0,
    ("u", "throttle"): 2.0,
}
for _seg, _side in (("elevator_lo", -1), ("elevator_li", -1), ("elevator_ri", 1),
                    ("elevator_ro", 1)):
    B_ENTRIES.update({("q", _seg): -20.0, ("w", _seg): -2.0, ("p", _seg): -_side * 3.0})
for _seg in ("rudder_u", "rudder_l"):
    B_ENTRIES.update({("r", _seg): -15.0, ("v", _seg): 4.0, ("p", _seg): 1.5})
for _seg, _side in (("spoiler_ib_l", -1), ("spoiler_ob_l", -1), ("spoiler_ib_r", 1),
                    ("spoiler_ob_r", 1)):
    B_ENTRIES[("p", _seg)] = _side * 10.0


def model() -> tuple[np.ndarray, np.ndarray]:
    a = np.zeros((len(STATES), len(STATES)))
    b = np.zeros((len(STATES), len(INPUTS)))
    for (row, col), val in A_ENTRIES.items():
        a[STATES.index(row), STATES.index(col)] = val
    for (row, col), val in B_ENTRIES.items():
        b[STATES.index(row), INPUTS.index(col)] = val
    return a, b


def design(**kw):
    from controllers.design import design_airstar

    a, b = model()
    return design_airstar(a, b, STATES, INPUTS, np.array([U0, 0.0, W0, 0.0, 0.0, 0.0]),
                          np.zeros(16), 0.5, SENSOR_FIELDS,
                          {"alt_ft": 800.0, "alpha_deg": 3.0, "airspeed_ft_s": 147.8}, **kw)
