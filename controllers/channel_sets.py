"""Channel sets of a design: which independent control channels it has, which T2 surface
segments each drives (the mixing, `controllers.design.mixing_matrix`), how the nominal law
gangs them to roll, pitch and yaw, and the seed's Gamma_kappa2 on them. Data only;
`controllers.design` builds the design on a set and keeps every name here importable.
"""

from __future__ import annotations

# Six two-sided channels (the spoilers only deflect up, so a design about zero spoiler would be
# one-sided; they stay at trim). Losing any one keeps roll, pitch and yaw controllable.
AIRSTAR_CHANNELS: dict[str, tuple[str, ...]] = {
    "elevator_left": ("elevator_lo", "elevator_li"),
    "elevator_right": ("elevator_ri", "elevator_ro"),
    "aileron_left": ("aileron_l",),
    "aileron_right": ("aileron_r",),
    "rudder_upper": ("rudder_u",),
    "rudder_lower": ("rudder_l",),
}
# Ganging of the nominal law (M x 3, columns roll pitch yaw): ailerons differential for roll,
# elevators together for pitch, rudders together for yaw. G = S (B_moment S)^-1 then decouples.
AIRSTAR_GANGING: dict[str, tuple[float, float, float]] = {
    "elevator_left": (0.0, 1.0, 0.0),
    "elevator_right": (0.0, 1.0, 0.0),
    "aileron_left": (1.0, 0.0, 0.0),
    "aileron_right": (-1.0, 0.0, 0.0),
    "rudder_upper": (0.0, 0.0, 1.0),
    "rudder_lower": (0.0, 0.0, 1.0),
}
# Seed Section 4.7, Gamma_kappa2 = diag[10 1 10 10 50 10] over (elevator, aileron, rudder,
# left spoilers, right spoilers, stabilizer): mapped to the channels by surface type.
AIRSTAR_GAMMA_KAPPA2 = {"elevator_left": 10.0, "elevator_right": 10.0, "aileron_left": 1.0,
                        "aileron_right": 1.0, "rudder_upper": 10.0, "rudder_lower": 10.0}
# ---- channel sets: which independent channels the design has (`CHANNEL_SETS`) ----------------
# `airstar` is the set above. `seed-gtm-6` is the seed's Section 4.7 set, "M = 6 independent
# control channels: elevator, aileron, rudder, left and right spoilers, and stabilizer" (the
# text after eq 152), which is the input grouping of NASA GTM_DesignSim's linear model
# (gtm_design/mfiles/linmodel.m: Elevator = the four elevator segments, Aileron = left +
# right, Rudder = upper + lower, L/R Spoiler = inboard + outboard, Stabilizer, in degrees).
# Mapping decisions on the T2 (README, "The GTM damage cards of Section 4.7"):
# * aileron: one differential channel, + = left trailing edge down, right up (the sign of
#   harness.aircraft.trim.surfaces_from_controls), so "-aileron_r" below: weight -1;
# * spoilers: the T2's panels deflect up only (0..15 deg inboard, 0..45 deg outboard,
#   aircraft/gtm_t2/t2_params.json). Each side's channel stays two-sided in the design, about
#   the spoilers' trim of 0, and the negative half is cut at the surface's stop by the T2's
#   position limit (as GTM_DesignSim's position limits cut it on the GTM); its B column is the
#   upward slope (harness.flight.seed_channels: a one-sided difference; a central difference at the
#   stop halves it). No preload, so trim, drag and the undamaged plant are as in `airstar`;
# * stabilizer: the T2's horizontal stabilizer is ground-set (NASA's T2 data fix stab = 0,
#   ../shared/data/gtm_t2/README.md; only the GTM simulation can trim with it, trimgtm.m
#   'stab'), so no commanded stabilizer exists. The inboard elevator pair stands for it and
#   the outboard pair is the elevator channel: two distinct pitch effectors of the horizontal
#   tail, together the four elevators of NASA's Elevator input; the nominal law gangs both to
#   pitch, so its pitch is the `airstar` set's (both elevators together);
# * the nominal law (u_n through G, eq 151) uses elevator + stabilizer, aileron and rudder;
#   the spoilers are reached only by the adaptive element's direct per-channel output
#   W^T beta of eq 152 (their ganging is 0: a one-sided surface cannot serve a two-sided G).
AIRSTAR = "airstar"
SEED_GTM_6 = "seed-gtm-6"
SEED_GTM_6_CHANNELS: dict[str, tuple[str, ...]] = {
    "elevator": ("elevator_lo", "elevator_ro"),
    "aileron": ("aileron_l", "-aileron_r"),
    "rudder": ("rudder_u", "rudder_l"),
    "spoilers_left": ("spoiler_ib_l", "spoiler_ob_l"),
    "spoilers_right": ("spoiler_ib_r", "spoiler_ob_r"),
    "stabilizer": ("elevator_li", "elevator_ri"),
}
SEED_GTM_6_GANGING: dict[str, tuple[float, float, float]] = {
    "elevator": (0.0, 1.0, 0.0),
    "aileron": (1.0, 0.0, 0.0),
    "rudder": (0.0, 0.0, 1.0),
    "spoilers_left": (0.0, 0.0, 0.0),
    "spoilers_right": (0.0, 0.0, 0.0),
    "stabilizer": (0.0, 1.0, 0.0),
}
# Gamma_kappa2 = diag[10 1 10 10 50 10] of eq 153 in the seed's channel order, as printed.
SEED_GTM_6_GAMMA_KAPPA2 = {"elevator": 10.0, "aileron": 1.0, "rudder": 10.0,
                           "spoilers_left": 10.0, "spoilers_right": 50.0, "stabilizer": 10.0}
# Spoiler segments of a channel set whose design B columns are the upward (one-sided) slope.
ONE_SIDED_SEGMENTS = ("spoiler_ib_l", "spoiler_ob_l", "spoiler_ib_r", "spoiler_ob_r")
CHANNEL_SETS: dict[str, tuple[dict, dict]] = {
    AIRSTAR: (AIRSTAR_CHANNELS, AIRSTAR_GANGING),
    SEED_GTM_6: (SEED_GTM_6_CHANNELS, SEED_GTM_6_GANGING),
}
CHANNEL_SET_NAMES = tuple(CHANNEL_SETS)
