"""The AirSTAR design (Section 4.7) as data: design model, control allocation, LQR-PI baseline,
reference model, Lyapunov P, the adaptive laws' parameters, and (`with_margins`) loop margins.

Design model (9 states, SI units, deviations from trim): x = [u v w p q r p_I q_I r_I] with
plant states [u v w p q r] (m/s, rad/s) from the linearization (phi, theta, psi, h dropped: "roll
and pitch attitude are not used in the design") and integrators p_I = int(p_cmd - p) etc. (eq 146
generalized to three axes). Inputs are M control channels (rad), each driving one or more T2
surface segments through the mixing matrix; the nominal law acts through the allocation
G (M x 3) on the effective control u_n (angular acceleration, rad/s^2) of the three axes:
    dx/dt = A x + B [G u_n - u_ad] + B_c r,   u_n = -K1 x + K2 r,   r = [p_cmd q_cmd r_cmd]
    A_m = A - B G K1,  B_m = B_c + B G K2  (Assumption 2.2, eqs 147-149),  eq 8 gives P.

Units of the adaptive element (a consistent choice; the seed does not state them): the laws
work in x_bar = D_x x with channels in degrees, and P solves eq 8 for A_m_bar = D_x A_m D_x^-1
with the seed's Q_m. The seed's gains (Q_m, Gamma_kappa2, kappa_12, ...) belong to NASA's GTM
linear model, whose velocities are in ft/s, rates in rad/s and surface inputs in degrees: the
`seed-gtm` gain set keeps those units (`SEED_STATE_SCALE`; in SI radians the same gains give
an error-feedback gain B Gamma B^T P near 6e4 rad/s, far beyond a 200 Hz frame). The `flight`
set measures u v w in units of the trim airspeed (`airspeed_units`: v/V ~ beta, w/V ~ the
change of alpha, rad), so that the sigmoids of the basis and the K_1e regressor of eq 154 stay
in their linear range in the T2's drift and turbulence (in ft/s they saturate;
controllers.analysis.flight_gain_set, docs/guide/test-article.md).
"""

from __future__ import annotations

import json
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from functools import cached_property

import numpy as np

# The channel sets; the names not used here stay importable from this module (noqa).
from controllers.channel_sets import (
    AIRSTAR,  # noqa: F401
    AIRSTAR_CHANNELS,
    AIRSTAR_GAMMA_KAPPA2,
    AIRSTAR_GANGING,
    CHANNEL_SET_NAMES,  # noqa: F401
    CHANNEL_SETS,  # noqa: F401
    ONE_SIDED_SEGMENTS,  # noqa: F401
    SEED_GTM_6,  # noqa: F401
    SEED_GTM_6_CHANNELS,  # noqa: F401
    SEED_GTM_6_GAMMA_KAPPA2,
    SEED_GTM_6_GANGING,  # noqa: F401
)
from controllers.errors import AllocationError, DesignMismatchError
from controllers.margins import DiskMargin, LoopMargin, disk_margin, loop_margins

SCHEMA = "airstar-design/1"
AIRCRAFT_ID = "gtm_t2"
FRAME_DT_S = 1.0 / 200.0
PLANT_STATES = ("u", "v", "w", "p", "q", "r")
RATE_STATES = ("p", "q", "r")
DESIGN_STATES = PLANT_STATES + ("p_int", "q_int", "r_int")
AXES = ("roll", "pitch", "yaw")

SEED_Q_M = (1e-4, 1e-2, 1e-3, 60.0, 30.0, 15.0, 10.0, 10.0, 10.0)  # Section 4.7, eq 8
FT_PER_M = 1.0 / 0.3048
DEG_PER_RAD = 180.0 / np.pi
# D_x of the adaptive element's coordinates (see module docstring), design-state order.
SEED_STATE_SCALE = (FT_PER_M, FT_PER_M, FT_PER_M, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)


def airspeed_units(trim_plant: np.ndarray) -> tuple[float, ...]:
    """D_x with u v w per unit of the trim airspeed (1 / |V| in 1/(m/s)), rates and
    integrators in rad/s and rad: the `flight` gain set's units (module docstring)."""
    v = float(np.linalg.norm(np.asarray(trim_plant, dtype=float)[:3]))
    return (1.0 / v,) * 3 + (1.0,) * 6


@dataclass(frozen=True)
class LQRWeights:
    """Baseline LQR weights (diagonals) on the 9 design states [u v w p q r p_I q_I r_I]
    (SI: m/s, rad/s, rad) and the 3 effective controls u_n (rad/s^2 of roll, pitch, yaw
    acceleration, since B_moment G = I).

    Written specification of the baseline (checked by `controllers.requirements`, printed by
    `harness design`), the properties of AirSTAR's flown baseline:
    * piloted rate-command response, MIL-F-8785C Level 1 for a Class III airplane, Category A,
      times scaled to the 5.5 % dynamically scaled T2 by sqrt(0.055) (Froude scaling): roll
      mode time constant <= 1.4 s full scale (0.33 s), short-period damping 0.35..1.30,
      dutch roll damping >= 0.19 and zeta * omega >= 0.35 rad/s full scale (1.49 rad/s);
    * flown time-delay margin >= 0.12 s on top of AirSTAR's inherent loop latencies;
    * sensitive to the seed's faults: its dutch roll visibly less damped under C_l_p +0.2.
    The roll loop is therefore integral-dominated (little roll-rate feedback, so the
    airframe's own roll damping, which C_l_p +0.2 halves, still matters), yaw rate is weighted
    300 (the yaw damper) and the yaw control 30x (the yaw loop sets the delay margin). The
    roll integrator weight and the yaw control weight are where the requirements meet (delay
    margin against roll response); `harness design` prints what these weights give, and
    docs/guide/test-article.md how they were chosen. Two modes stay slow whatever the weights
    (airspeed, no throttle; side force with the yaw integrator); roll and pitch rate commands,
    the AirSTAR cards, do not use them.
    """

    state: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 1.0, 300.0, 3000.0, 2000.0, 1000.0)
    control: tuple[float, float, float] = (1.0, 1.0, 30.0)


@dataclass(frozen=True)
class LoopDynamics:
    """What the vehicle puts in every loop besides the airframe, for the linear analysis:
    first-order actuators (Hz), the total pure delay (s: actuator command delay, uplink,
    sensor bus, half a frame of hold) and the first-order anti-aliasing filter (Hz) on the
    fed-back sensors. 0 = absent. The harness fills it from the model's parameter file."""

    actuator_hz: float = 0.0
    delay_s: float = 0.0
    filter_hz: float = 0.0

    def response(self, w: np.ndarray) -> np.ndarray:
        """The scalar loop factor at jw (len(w),), complex."""
        s = 1j * np.asarray(w, dtype=float)
        out = np.exp(-s * self.delay_s)
        for hz in (self.actuator_hz, self.filter_hz):
            if hz > 0.0:
                out = out / (1.0 + s / (2.0 * np.pi * hz))
        return out


@dataclass(frozen=True)
class DFMRACParams:
    """DF-MRAC + ALR (eqs 153-155); the defaults are the seed's Section 4.7 values, the
    `seed-gtm` gain set (`GAIN_SETS`); `controllers.analysis.flight_gain_set` derives the
    `flight` set from them.

    Xi_11 acts on K_1e (9 x 3) from the left (eq 125: Xi_11 in R^{n x n}) so the seed's
    "0.1 I_3" is taken as 0.1 I_9; Xi_21 = 0.1 I_3 (three rate commands; the seed had two).
    kappa_12 (the seed writes both kappa_12 and kappa_21) is the K_1e gain of eq 142.

    On the T2 the K_1e/K_2e gains of eqs 154-155, not Gamma alone, set the flown delay margin,
    so the flight set scales all three learning rates (controllers.analysis.flight_gain_set;
    the measurements behind it: docs/guide/test-article.md).
    """

    omega1: float = 0.1
    gamma_kappa2: tuple[float, ...] = ()   # per channel; () -> AIRSTAR_GAMMA_KAPPA2
    tau_s: float = 0.5
    xi11: float = 0.1
    xi21: float = 0.1
    kappa12: float = 0.05
    kappa22: float = 0.05
    tau1e_s: float = 0.5
    tau2e_s: float = 0.5
    kappa_m: float = 5.0


SEED_GTM = "seed-gtm"
# The same gains read with NASA's linear model taking surface inputs in radians (velocities
# still ft/s): one of the damage cards' readings (harness.research.damage_readings). GTM_DesignSim's
# linmodel.m takes them in degrees (its trim biases and limits are degrees, trimgtm.m), the
# `seed-gtm` set.
SEED_GTM_RAD = "seed-gtm-rad"
FLIGHT = "flight"
GAIN_SET_NAMES = (FLIGHT, SEED_GTM, SEED_GTM_RAD)


@dataclass(frozen=True)
class MRACParams:
    """Standard MRAC, eq 7 with sigma (eq 36), e (eq 10) and ALR (eq 33) modifications.

    The seed gives no MRAC gains for the GTM; these defaults are ours: gamma = 10 (the size of
    DF-MRAC's Gamma_kappa2), a light e-modification sigma_e = 0.01 to bound the weights, and
    k_grad = kappa_m = 5 so the ALR term matches DF-MRAC's. Same basis, P and units as DF-MRAC.
    """

    gamma: float = 10.0
    sigma: float = 0.0
    e_sigma: float = 0.01
    k_grad: float = 5.0


@dataclass(frozen=True)
class Design:
    """Everything a ground process needs to run the AirSTAR laws, as plain arrays (SI, rad)."""

    aircraft: str
    condition: dict                       # alt_ft, alpha_deg, airspeed_ft_s (provenance)
    dt_s: float
    sensor_fields: tuple[str, ...]        # order of the measurement array y
    channels: tuple[str, ...]             # M channel names
    segments: tuple[str, ...]             # the aircraft's surface segments
    mixing: np.ndarray                    # (n_seg, M): segment increment = mixing @ channel incr.
    trim_surfaces: np.ndarray             # (n_seg,) rad
    trim_throttle: float
    trim_plant: np.ndarray                # (6,) u v w (m/s) p q r (rad/s) at trim
    trim_channels: np.ndarray             # (M,) rad
    a_plant: np.ndarray                   # (6, 6)
    b_plant: np.ndarray                   # (6, M) per rad of channel
    a: np.ndarray                         # (9, 9) design model
    b: np.ndarray                         # (9, M)
    b_cmd: np.ndarray                     # (9, 3) integrator inputs
    ganging: np.ndarray                   # (M, 3)
    allocation: np.ndarray                # G (M, 3)
    k1: np.ndarray                        # (3, 9)
    k2: np.ndarray                        # (3, 3)
    a_m: np.ndarray                       # (9, 9) reference model
    b_m: np.ndarray                       # (9, 3)
    q_m: np.ndarray                       # (9,) diagonal of Q_m
    adaptive_state_scale: np.ndarray      # (9,) D_x: x_bar = D_x x (seed units)
    adaptive_channel_scale: float         # channel unit of the adaptive element per rad (deg)
    p: np.ndarray                         # (9, 9) eq 8 for A_m_bar = D_x A_m D_x^-1, Q_m
    lqr: LQRWeights = field(default_factory=LQRWeights)
    loop: LoopDynamics = field(default_factory=LoopDynamics)
    gain_set: str = SEED_GTM                    # name of the `dfmrac` parameter set
    dfmrac: DFMRACParams = field(default_factory=DFMRACParams)
    mrac: MRACParams = field(default_factory=MRACParams)
    # filled by with_margins (analysis), empty on the run path
    margins: tuple[LoopMargin, ...] = ()         # one channel broken, the others closed
    axis_margins: tuple[LoopMargin, ...] = ()    # one axis of u_n broken, the others closed
    disk_margins: dict = field(default_factory=dict)  # all channels / all axes at once

    @property
    def reference_poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.a_m)

    def gamma_kappa2(self) -> np.ndarray:
        """Gamma_kappa2 of eq 153 as a per-channel vector (M,)."""
        if self.dfmrac.gamma_kappa2:
            return np.asarray(self.dfmrac.gamma_kappa2, dtype=float)
        table = {**AIRSTAR_GAMMA_KAPPA2, **SEED_GTM_6_GAMMA_KAPPA2}
        return np.array([table.get(c, 10.0) for c in self.channels])

    def adaptive_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The adaptive element's coordinates: D_x (n,), B_bar = D_x B / c (n, M) per channel
        unit (deg), G_bar = c G (M, 3); c = adaptive_channel_scale."""
        d, c = self.adaptive_state_scale, self.adaptive_channel_scale
        return d.copy(), d[:, None] * self.b / c, c * self.allocation

    def segment_commands(self, channel_cmd: np.ndarray) -> np.ndarray:
        """Total segment deflections (n_seg,) rad for total channel deflections (M,) rad:
        trim_surfaces + mixing (channel_cmd - trim_channels)."""
        out = self.mixing.dot(channel_cmd)
        out += self.segment_offset
        return out

    @cached_property
    def segment_offset(self) -> np.ndarray:
        """trim_surfaces - mixing trim_channels (n_seg,): one product per frame, not two."""
        return self.trim_surfaces - self.mixing @ self.trim_channels

    def with_params(self, **changes) -> Design:
        """A copy with adaptive/baseline parameter sets replaced (dfmrac=..., mrac=...)."""
        return replace(self, **changes)

    def with_adaptive_units(self, state_scale: tuple[float, ...]) -> Design:
        """A copy whose adaptive element works in x_bar = D_x x for D_x = state_scale (n,),
        with P of eq 8 solved again in those units."""
        d_x = np.asarray(state_scale, dtype=float)
        p = lyapunov_p(d_x[:, None] * self.a_m / d_x[None, :], np.diag(self.q_m))
        return replace(self, adaptive_state_scale=d_x, p=p)

    def with_seed_gains(self) -> Design:
        """The `seed-gtm` gain set: the seed's Section 4.7 values in the seed's units."""
        return self.with_adaptive_units(SEED_STATE_SCALE).with_params(
            dfmrac=DFMRACParams(), gain_set=SEED_GTM)

    def with_seed_gains_rad(self) -> Design:
        """The `seed-gtm-rad` gain set: the seed's values, velocities in ft/s, channels in rad
        (B_bar = D_x B, 57.3x the `seed-gtm` set's per channel unit)."""
        return replace(self.with_seed_gains(), adaptive_channel_scale=1.0,
                       gain_set=SEED_GTM_RAD)

    # ---- serialization -------------------------------------------------------------------
    def to_dict(self) -> dict:
        out: dict = {"schema": SCHEMA}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                out[f.name] = v.tolist()
            elif f.name in ("margins", "axis_margins"):
                out[f.name] = [m.to_dict() for m in v]
            elif f.name == "disk_margins":
                out[f.name] = {k: m.to_dict() for k, m in v.items()}
            elif f.name in ("lqr", "loop", "dfmrac", "mrac"):
                out[f.name] = asdict(v)
            elif isinstance(v, tuple):
                out[f.name] = list(v)
            else:
                out[f.name] = v
        return out

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_dict(cls, data: dict, aircraft: str | None = AIRCRAFT_ID) -> Design:
        """Load a design; refuse one for another aircraft (or schema) with one line."""
        if not isinstance(data, dict) or data.get("schema") != SCHEMA:
            got = data.get("schema") if isinstance(data, dict) else type(data).__name__
            raise DesignMismatchError(
                f"not an AirSTAR design (schema {got!r}, expected {SCHEMA!r})")
        if aircraft is not None and data.get("aircraft") != aircraft:
            raise DesignMismatchError(
                f"design is for aircraft {data.get('aircraft')!r}, not {aircraft!r}")
        kw: dict = {}
        for f in fields(cls):
            if f.name not in data:
                if f.default is not MISSING or f.default_factory is not MISSING:
                    continue
                raise DesignMismatchError(f"design is missing the field {f.name!r}")
            try:
                kw[f.name] = cls._field_from_data(f.name, data[f.name])
            except (TypeError, ValueError, AttributeError) as exc:
                raise DesignMismatchError(f"design field {f.name!r} is malformed: {exc}"
                                          ) from None
        try:
            design = cls(**kw)
        except (TypeError, ValueError) as exc:
            raise DesignMismatchError(f"design is malformed: {exc}") from None
        n_seg, m = len(design.segments), len(design.channels)
        for name, shape in (("mixing", (n_seg, m)), ("trim_surfaces", (n_seg,)),
                            ("trim_channels", (m,))):
            got = np.shape(getattr(design, name))
            if got != shape:  # what the ground's frame multiplies: refused before it flies
                raise DesignMismatchError(f"design field {name!r} has shape {got}, expected "
                                          f"{shape} ({n_seg} segments, {m} channels)")
        return design

    @staticmethod
    def _field_from_data(name: str, v):
        """Field `name` of a design from its JSON value; numeric arrays must be finite."""
        if name in ("margins", "axis_margins"):
            return tuple(LoopMargin(**m) for m in v)
        if name == "disk_margins":
            return {k: DiskMargin(**m) for k, m in v.items()}
        if name == "lqr":
            return LQRWeights(**{k: tuple(x) for k, x in v.items()})
        if name == "dfmrac":
            return DFMRACParams(**{k: tuple(x) if isinstance(x, list) else x
                                   for k, x in v.items()})
        if name == "mrac":
            return MRACParams(**v)
        if name == "loop":
            return LoopDynamics(**v)
        if name in ("sensor_fields", "channels", "segments"):
            return tuple(v)
        if isinstance(v, list):
            arr = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(arr)):
                raise ValueError("holds a non-finite number")
            return arr
        return v

    @classmethod
    def from_json(cls, text: str, aircraft: str | None = AIRCRAFT_ID) -> Design:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DesignMismatchError(f"design is not valid JSON: {exc}") from None
        return cls.from_dict(data, aircraft)


# ---- design steps ------------------------------------------------------------------------

def mixing_matrix(segments: tuple[str, ...], channels: dict[str, tuple[str, ...]]) -> np.ndarray:
    """(n_seg, M) matrix: segment s moves with channel c (weight 1) if s is listed under c,
    against it (weight -1) if listed as "-s" (the seed's one differential aileron)."""
    mix = np.zeros((len(segments), len(channels)))
    for j, segs in enumerate(channels.values()):
        for entry in segs:
            s, w = (entry[1:], -1.0) if entry.startswith("-") else (entry, 1.0)
            if s not in segments:
                raise AllocationError(f"channel segment {s!r} is not a surface of the model")
            mix[segments.index(s), j] = w
    if np.any(np.abs(mix).sum(axis=1) > 1):
        raise AllocationError("a surface segment is assigned to more than one channel")
    return mix


def control_allocation(b_moment: np.ndarray, ganging: np.ndarray,
                       channels: tuple[str, ...] | None = None,
                       cond_max: float = 1e8) -> np.ndarray:
    """G = S (B_mom S)^-1 (M x 3), so that B_mom G = I: u_n is the commanded p, q, r acceleration.

    Refuses a singular allocation (B_mom S not invertible) and a channel set that loses 3-axis
    moment control when any one channel fails (Assumption 4.2 with one zero in Lambda, eq 151).
    """
    m = b_moment.shape[1]
    names = channels or tuple(f"channel {j}" for j in range(m))
    bs = b_moment @ ganging
    cond = np.linalg.cond(bs)
    if not np.isfinite(cond) or cond > cond_max:
        raise AllocationError(
            f"control allocation is singular: B_moment G has condition number {cond:.3g}")
    scale = np.linalg.norm(b_moment, 2)
    for j in range(m):
        rest = np.delete(b_moment, j, axis=1)
        if np.linalg.matrix_rank(rest, tol=1e-6 * scale) < 3:
            raise AllocationError(
                f"losing channel {names[j]!r} leaves fewer than 3 controllable moments")
    return ganging @ np.linalg.inv(bs)


def augment_with_integrators(a_plant: np.ndarray, b_plant: np.ndarray,
                             rate_index: tuple[int, ...] = (3, 4, 5)):
    """Design model with integrators of the rate errors: returns A (9x9), B (9xM), B_c (9x3)."""
    n, m = b_plant.shape
    k = len(rate_index)
    c = np.zeros((k, n))
    c[np.arange(k), list(rate_index)] = 1.0
    a = np.zeros((n + k, n + k))
    a[:n, :n] = a_plant
    a[n:, :n] = -c                                  # d(x_I)/dt = r - C x   (eq 146)
    b = np.vstack([b_plant, np.zeros((k, m))])
    b_c = np.vstack([np.zeros((n, k)), np.eye(k)])
    return a, b, b_c


def lqr(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """K = R^-1 B^T X with X the stabilizing solution of the continuous algebraic Riccati eq."""
    import scipy.linalg  # here: the aircraft side reads designs without solving one

    x = scipy.linalg.solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ x)


def lyapunov_p(a_m: np.ndarray, q_m: np.ndarray) -> np.ndarray:
    """P > 0 with 0 = A_m^T P + P A_m + Q_m (eq 8)."""
    import scipy.linalg

    p = scipy.linalg.solve_continuous_lyapunov(a_m.T, -q_m)
    return 0.5 * (p + p.T)


def design_airstar(a_full: np.ndarray, b_full: np.ndarray, states: tuple[str, ...],
                   inputs: tuple[str, ...], trim_plant: np.ndarray, trim_surfaces: np.ndarray,
                   trim_throttle: float, sensor_fields: tuple[str, ...], condition: dict,
                   aircraft: str = AIRCRAFT_ID, dt_s: float = FRAME_DT_S,
                   channels: dict[str, tuple[str, ...]] | None = None,
                   ganging: dict[str, tuple[float, float, float]] | None = None,
                   weights: LQRWeights | None = None, q_m: tuple[float, ...] = SEED_Q_M,
                   dfmrac: DFMRACParams | None = None, mrac: MRACParams | None = None,
                   loop: LoopDynamics | None = None,
                   state_scale: tuple[float, ...] | None = None,
                   channel_scale: float = DEG_PER_RAD) -> Design:
    """Build the design from a linearization (A, B with state/input names) at a trim point.

    state_scale: D_x of the adaptive element (default `airspeed_units`, the flight set's)."""
    channels = dict(channels or AIRSTAR_CHANNELS)
    ganging = dict(ganging or AIRSTAR_GANGING)
    weights = weights or LQRWeights()
    names = tuple(channels)
    if set(ganging) != set(names):
        raise AllocationError("the ganging must list exactly the channels")
    missing = [s for s in PLANT_STATES if s not in states]
    if missing:
        raise DesignMismatchError(f"linear model lacks the states {missing}")
    segments = tuple(i for i in inputs if i != "throttle")
    si = [states.index(s) for s in PLANT_STATES]
    seg_cols = [inputs.index(s) for s in segments]
    mix = mixing_matrix(segments, channels)
    a_p = np.asarray(a_full, dtype=float)[np.ix_(si, si)]
    b_p = np.asarray(b_full, dtype=float)[np.ix_(si, seg_cols)] @ mix
    s_mat = np.array([ganging[c] for c in names], dtype=float)
    g = control_allocation(b_p[3:6, :], s_mat, names)
    a, b, b_c = augment_with_integrators(a_p, b_p)
    bg = b @ g
    k1 = lqr(a, bg, np.diag(weights.state), np.diag(weights.control))
    k2 = np.zeros((3, 3))
    a_m = a - bg @ k1
    b_m = b_c + bg @ k2
    if np.max(np.linalg.eigvals(a_m).real) >= 0.0:
        raise AllocationError("the LQR reference model A_m is not Hurwitz")
    q_m_arr = np.asarray(q_m, dtype=float)
    d_x = np.asarray(state_scale or airspeed_units(trim_plant), dtype=float)
    p = lyapunov_p(d_x[:, None] * a_m / d_x[None, :], np.diag(q_m_arr))
    trim_surfaces = np.asarray(trim_surfaces, dtype=float)
    counts = np.abs(mix).sum(axis=0)
    trim_channels = (mix.T @ trim_surfaces) / counts  # the mean (signed) trim of its segments
    design = Design(
        aircraft=aircraft, condition=dict(condition), dt_s=float(dt_s),
        sensor_fields=tuple(sensor_fields), channels=names, segments=segments, mixing=mix,
        trim_surfaces=trim_surfaces, trim_throttle=float(trim_throttle),
        trim_plant=np.asarray(trim_plant, dtype=float), trim_channels=trim_channels,
        a_plant=a_p, b_plant=b_p, a=a, b=b, b_cmd=b_c, ganging=s_mat, allocation=g,
        k1=k1, k2=k2, a_m=a_m, b_m=b_m, q_m=q_m_arr, adaptive_state_scale=d_x,
        adaptive_channel_scale=float(channel_scale), p=p, lqr=weights,
        loop=loop or LoopDynamics(),
        dfmrac=dfmrac or DFMRACParams(), mrac=mrac or MRACParams())
    return design


def with_margins(design: Design) -> Design:
    """`design` with the baseline's loop and disk margins at the plant input filled in.

    Analysis, not flight data (~1 s on the T2, the bulk of a design's cost): `harness design`
    and the design tests call it; the run path (runner, sweep, campaign) does not need it.
    """
    a, b, g, k1 = design.a, design.b, design.allocation, design.k1
    bg = b @ g
    return replace(design,
                   margins=tuple(loop_margins(a, b, g @ k1, design.channels)),
                   axis_margins=tuple(loop_margins(a, bg, k1, AXES)),
                   disk_margins={"channels": disk_margin(a, b, g @ k1),
                                 "axes": disk_margin(a, bg, k1)})
