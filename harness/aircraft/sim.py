"""JSBSim wrapper for the T2: load from the repo, initialise, step at 200 Hz, SI sensor frames.

SI units and radians at this boundary; JSBSim's feet live only inside this module.
"""

from __future__ import annotations

import json
import math
import os
import threading
import warnings
from dataclasses import astuple, dataclass, fields
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from harness.aircraft import fast_paths
from harness.aircraft.model_params import model_params
from harness.aircraft.surfaces import DAMAGE_CASES, SEGMENTS
from harness.aircraft.t2_data import SURFACE_LIMITS_RAD
from harness.core.errors import HarnessError
from harness.core.frame import FRAME_DT  # s, AirSTAR telemetry and control frame
from harness.core.paths import AIRCRAFT_ROOT, T2_MODEL_NAME

FT = 0.3048  # m per ft
_TWO_PI = 2.0 * math.pi

class SensorFrame(NamedTuple):
    """What the aircraft's sensors report in one frame (true values; noise is added later).

    t [s]; p q r [rad/s] body rates; alpha beta [rad]; V [m/s] true airspeed; u v w [m/s] body
    velocity; phi theta psi [rad]; ax ay az [m/s^2] body-axis specific force (accelerometer,
    az ~ -g in level flight); h [m] altitude above sea level.
    """

    t: float
    p: float
    q: float
    r: float
    alpha: float
    beta: float
    V: float
    u: float
    v: float
    w: float
    phi: float
    theta: float
    psi: float
    ax: float
    ay: float
    az: float
    h: float

    def as_array(self) -> np.ndarray:
        """The 17 fields in SENSOR_FIELDS order, float64."""
        return np.array(self, dtype=float)


# A NamedTuple (not a frozen dataclass): built once per frame, and tuple construction is ~4x
# cheaper than a frozen dataclass's per-field __setattr__.
SENSOR_FIELDS: tuple[str, ...] = SensorFrame._fields

# JSBSim properties behind each sensor field, in SENSOR_FIELDS order (JSBSim units: ft, ft/s,
# lbf; `T2Sim.frame` converts to SI).
_SENSOR_PROPS: tuple[str, ...] = (
    "simulation/sim-time-sec",
    "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
    "aero/alpha-rad", "aero/beta-rad",
    "velocities/vt-fps", "velocities/u-fps", "velocities/v-fps", "velocities/w-fps",
    "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
    "forces/fbx-total-lbs", "forces/fby-total-lbs", "forces/fbz-total-lbs",  # / mass
    "position/h-sl-ft",
)


@dataclass(frozen=True)
class AircraftState:
    """Rigid-body state in SI: u v w [m/s], p q r [rad/s], phi theta psi [rad], h [m]."""

    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    phi: float
    theta: float
    psi: float
    h: float

    def as_array(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)

    @classmethod
    def from_array(cls, x: np.ndarray) -> AircraftState:
        return cls(*(float(v) for v in x))


STATE_NAMES: tuple[str, ...] = tuple(f.name for f in fields(AircraftState))


# FGNetFDM's surface fields (FlightGear net_fdm.hxx: elevator, aileron and rudder -1..1,
# flaps and spoilers 0..1) by the FCS property JSBSim's FGOutputFG reads each from, and the
# T2 segments averaged into it; `_norm` scales a position by its travel to that side
FG_SURFACE_NORMS: dict[str, tuple[str, ...]] = {
    "fcs/elevator-pos-norm": SEGMENTS[0:4],
    "fcs/left-aileron-pos-norm": ("aileron_l",),
    "fcs/right-aileron-pos-norm": ("aileron_r",),
    "fcs/rudder-pos-norm": SEGMENTS[6:8],
    "fcs/spoiler-pos-norm": SEGMENTS[8:12],
    "fcs/flap-pos-norm": SEGMENTS[12:16],
}


def _norm(segment: str, position_rad: float) -> float:
    """A segment's position over its travel to that side (t2_data.SURFACE_LIMITS_RAD):
    -1..1, 0..1 for a surface that moves one way (flaps, spoilers)."""
    lo, hi = SURFACE_LIMITS_RAD[segment]
    if position_rad >= 0.0:
        return position_rad / hi if hi > 0.0 else 0.0
    return -position_rad / lo if lo < 0.0 else 0.0


def _quiet_jsbsim() -> None:
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0


class T2Sim:
    """The T2 in JSBSim, stepped at a fixed frame rate.

    Parameters
    ----------
    aircraft_dir: folder holding ``<model>/<model>.xml`` (default: the repo's ``aircraft/``).
    model: aircraft name (default ``gtm_t2``).
    dt: frame step [s]; the model is generated for 1/200 s (command delay and ECU in frames).
    """

    def __init__(self, aircraft_dir: Path | None = None, model: str = T2_MODEL_NAME,
                 dt: float = FRAME_DT) -> None:
        import jsbsim

        aircraft_dir = Path(aircraft_dir) if aircraft_dir is not None else AIRCRAFT_ROOT
        xml = aircraft_dir / model / f"{model}.xml"
        if not xml.is_file():
            raise HarnessError(f"unknown aircraft: no JSBSim model at {xml}")
        params_file = aircraft_dir / model / "t2_params.json"
        generated_dt = (json.loads(params_file.read_text())["frame_dt_s"]
                        if params_file.is_file() else dt)
        if not math.isclose(dt, generated_dt, rel_tol=1e-12):
            raise HarnessError(f"the model {model} was generated for dt = {generated_dt} s, "
                               f"not {dt} s")
        _quiet_jsbsim()
        # JSBSim resolves aircraft as <root>/<aircraft path>/<model>; never its bundled ones.
        self._fdm = jsbsim.FGFDMExec(str(aircraft_dir.parent), None)
        self._fdm.set_debug_level(0)
        self._fdm.set_aircraft_path(aircraft_dir.name)
        self._fdm.disable_output()
        # Before loading: JSBSim discretises filters and delays with the dt of load time.
        self._fdm.set_dt(dt)
        with _silenced_stdout():
            ok = self._fdm.load_model(model)
        if not ok:
            raise HarnessError(f"JSBSim could not load the aircraft model {xml}")
        self.dt = dt
        self.model = model
        self.aircraft_dir = aircraft_dir
        self.has_output = False  # an output directive added (`add_output`), kept by reset
        pm = self._fdm.get_property_manager()
        self._node = lambda name: pm.get_node(name, False)
        # bound methods looked up once, as tuples (the C fast path calls them every frame:
        # `harness.aircraft._frame`)
        self._sensor_getters = tuple(self._node(n).get_double_value for n in _SENSOR_PROPS)
        self._psi: float | None = None  # last heading reported, for unwrapping
        self._cmd_setters = tuple(self._node(f"fcs/{s}-cmd-rad").set_double_value
                                  for s in SEGMENTS)
        self._pos_getters = tuple(self._node(f"fcs/{s}-pos-rad").get_double_value
                                  for s in SEGMENTS)
        self._thr_setters = [self._node(f"fcs/throttle-cmd-norm[{i}]").set_double_value
                             for i in (0, 1)]
        self._mass = self._node("inertia/mass-slugs").get_double_value
        self._pristine: dict[str, float] = {}  # property -> its value as loaded, once written
        self._model_switches: list[str] | None = None  # simulation/models/* (for `reset`)

    # ------------------------------------------------------------------ properties

    def __getitem__(self, name: str) -> float:
        return float(self._fdm[name])

    def __setitem__(self, name: str, value: float) -> None:
        if name not in self._pristine:
            self._pristine[name] = float(self._fdm[name])
        self._fdm[name] = float(value)

    def setter(self, name: str):
        """A writer of property `name` for every frame: ``setter(name)(v)`` does what
        ``sim[name] = v`` does (its loaded value is kept for `reset`) without looking the
        property up by name each time."""
        if name not in self._pristine:
            self._pristine[name] = float(self._fdm[name])
        return self._node(name).set_double_value

    def getter(self, name: str):
        """A reader of property `name` for every frame: ``getter(name)()`` is ``sim[name]``
        without looking the property up by name each time."""
        node = self._node(name)
        if node is None:
            raise HarnessError(f"the JSBSim model has no property {name!r}")
        return node.get_double_value

    def add_output(self, directive: Path) -> bool:
        """Add a JSBSim output directive (an ``<output>`` file, read now) and switch output
        on for this instance (e.g. FlightGear's packet: `harness.flight.outside_view`); from
        then on every frame also writes the surface positions where that packet reads them
        (`_publish_surface_norms`)."""
        ok = bool(self._fdm.set_output_directive(str(directive)))
        self._fdm.enable_output()
        self.has_output = True
        self._norm_setters = [(self.setter(prop), segs)
                              for prop, segs in FG_SURFACE_NORMS.items()]
        return ok

    def _publish_surface_norms(self) -> None:
        """The segments' actual positions as JSBSim's FlightGear packet (FGOutputFG, FGNetFDM
        v24) reads them: FCS's normalised elevator, left/right aileron, rudder, flap and
        spoiler positions (`FG_SURFACE_NORMS`). The T2 model flies its 16 segments through
        properties of its own, so without this the packet carries zeros. Written before the
        frame runs: the packet of frame k carries the positions after frame k-1 (5 ms)."""
        pos = dict(zip(SEGMENTS, self.surface_position_list(), strict=True))
        for set_norm, segs in self._norm_setters:
            set_norm(sum(_norm(seg, pos[seg]) for seg in segs) / len(segs))

    def reset(self) -> None:
        """Back to the model as loaded, for the next run on this instance (far cheaper than a
        load): every property written through this wrapper (faults, damage,
        turbulence, gusts) gets its loaded value back; JSBSim re-initialises every model
        (FCS filters and actuators, engines, mass balance, the accelerations) and its clock
        with every model switched off for the IC pass that re-initialisation ends with, so
        no model output is left computed at the previous state (a run's first IC pass reads
        the accelerations, hence alphadot, of the pass before: a new FDM has zeros there);
        and the initial-condition object is put back where a new FDM has it (position,
        attitude, velocities, the latitude mode), since JSBSim's IC setters work from the
        IC's previous state. Without either, the first frames differ in the last bits;
        with both, a run repeats a new FDM's bit for bit, JSBSim's seeded turbulence and
        NASA's damage cases included (tests/test_sim_reuse.py).
        """
        for name, value in self._pristine.items():
            self._fdm[name] = value
        self._pristine.clear()
        if self._model_switches is None:  # the same catalog for the instance's life
            self._model_switches = [
                n.rpartition(" ")[0] for n in
                self._fdm.query_property_catalog("simulation/models/").splitlines() if n]
        switches = {name: self._fdm[name] for name in self._model_switches}
        for name in switches:
            self._fdm[name] = 0.0
        self._fdm.reset_to_initial_conditions(0)
        for name, on in switches.items():
            self._fdm[name] = on
        if not AS_LOADED_IC.is_file():  # JSBSim would abort the process on a missing file
            raise HarnessError(f"cannot reset the JSBSim model: its initial conditions file "
                               f"{AS_LOADED_IC} is missing (a broken install?)")
        self._fdm.get_ic().load(str(AS_LOADED_IC), False)
        self._fdm["ic/lat-gc-rad"] = 0.0  # the latitude mode of a new IC: geocentric

    @property
    def time(self) -> float:
        return float(self._fdm.get_sim_time())

    def surface_positions(self) -> np.ndarray:
        """Actual surface positions (after delay, actuator, stuck faults) [rad], shape (16,)."""
        return np.array(self.surface_position_list())

    def surface_position_list(self) -> list[float]:
        """`surface_positions` as a list, for a record kept frame by frame (made an array
        once, at the end)."""
        fast = fast_paths.frame
        if fast is not None:
            return fast.call_each(self._pos_getters)
        return [get() for get in self._pos_getters]

    def inertia_tensor(self) -> np.ndarray:
        """Current inertia tensor about the cg, body axes [slug ft^2], shape (3, 3)."""
        with warnings.catch_warnings():  # jsbsim returns a numpy.matrix
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            return np.array(self._fdm.get_mass_balance().get_J(), dtype=float)

    # ------------------------------------------------------------------ faults

    def set_damage(self, case: int) -> None:
        """Select NASA's damage case 1..6 (0 = undamaged); see DAMAGE_CASES."""
        if not 0 <= int(case) <= len(DAMAGE_CASES):
            raise HarnessError(f"unknown damage case {case}: use 0..{len(DAMAGE_CASES)}")
        self["fault/damage-case"] = int(case)

    def set_aero_increments(self, dCm_alpha: float = 0.0, alpha_ref: float = 0.0,
                            dCl_p: float = 0.0) -> None:
        """dCm = dCm_alpha (alpha - alpha_ref) [1/rad, rad]; dCl = dCl_p p b/(2V)."""
        self["fault/dCm_alpha"] = dCm_alpha
        self["fault/alpha_ref-rad"] = alpha_ref
        self["fault/dCl_p"] = dCl_p

    def set_effectiveness(self, segment: str, value: float) -> None:
        """Aero effectiveness of one segment, 0..1."""
        if segment not in SEGMENTS:
            raise HarnessError(f"unknown surface segment {segment!r}; known: {', '.join(SEGMENTS)}")
        if not 0.0 <= value <= 1.0:
            raise HarnessError(f"effectiveness of {segment} must be in 0..1, got {value}")
        self[f"fault/{segment}/effectiveness"] = value

    def set_stuck(self, segment: str, stuck: bool, position_rad: float | None = None) -> None:
        """Freeze a segment at position_rad (default: where it is now)."""
        if segment not in SEGMENTS:
            raise HarnessError(f"unknown surface segment {segment!r}; known: {', '.join(SEGMENTS)}")
        if position_rad is None:
            position_rad = self._fdm[f"fcs/{segment}-pos-rad"]
        self[f"fault/{segment}/stuck-rad"] = position_rad
        self[f"fault/{segment}/stuck"] = 1.0 if stuck else 0.0

    # ------------------------------------------------------------------ initialise and step

    def _set_inputs(self, surfaces: np.ndarray, throttle: float | np.ndarray) -> None:
        fast = fast_paths.frame  # the same calls from C, for a float64 (16,) command
        if fast is None or not fast.set_each(self._cmd_setters, surfaces):
            values = surfaces.tolist() if isinstance(surfaces, np.ndarray) else list(surfaces)
            if len(values) != len(SEGMENTS):
                raise ValueError(f"surface command must have {len(SEGMENTS)} values, "
                                 f"got {len(values)}")
            for setter, v in zip(self._cmd_setters, values, strict=True):
                setter(v)
        left, right = ((throttle, throttle) if isinstance(throttle, (int, float))
                       else (float(throttle[0]), float(throttle[1])))
        self._thr_setters[0](left)
        self._thr_setters[1](right)

    def _set_ic(self, state: AircraftState) -> None:
        if state.h < 0.0:
            raise HarnessError(f"altitude must be >= 0 ft, got {state.h / FT:.1f} ft")
        f = self._fdm
        f["ic/h-sl-ft"] = state.h / FT
        f["ic/u-fps"], f["ic/v-fps"], f["ic/w-fps"] = state.u / FT, state.v / FT, state.w / FT
        f["ic/p-rad_sec"], f["ic/q-rad_sec"], f["ic/r-rad_sec"] = state.p, state.q, state.r
        f["ic/phi-rad"], f["ic/theta-rad"], f["ic/psi-true-rad"] = state.phi, state.theta, state.psi
        f["ic/lat-geod-deg"], f["ic/long-gc-deg"] = 37.0870, -76.3813  # NASA Wallops-like site
        f["gear/gear-cmd-norm"] = 0.0

    def _settle_engines(self, throttle: float | np.ndarray) -> None:
        """Put both spool models at their steady state for the given throttle."""
        thr = np.broadcast_to(np.asarray(throttle, dtype=float), (2,))
        for side, t in zip(("left", "right"), thr, strict=True):
            rpm = float(np.interp(100.0 * np.clip(t, 0.0, 1.0), *_rpm_table()))
            self._fdm[f"propulsion/{side}/spool-x1"] = 0.0
            self._fdm[f"propulsion/{side}/spool-x2"] = rpm / 0.7314  # C x = rpm, A x + B u = 0

    def initialize(self, state: AircraftState, surfaces: np.ndarray, throttle: float,
                   gear_down: bool = False) -> SensorFrame:
        """Start at `state` with actuators, delays and engines at steady state."""
        self._set_inputs(surfaces, throttle)
        self._set_ic(state)
        self._fdm["gear/gear-cmd-norm"] = 1.0 if gear_down else 0.0
        self._fdm["gear/gear-pos-norm"] = 1.0 if gear_down else 0.0
        self._settle_engines(throttle)
        # Trim status makes JSBSim's actuators and delays start at their inputs.
        self._fdm.set_trim_status(True)
        self._fdm.run_ic()
        self._fdm.set_trim_status(False)
        self._psi = None
        return self.frame()

    def step(self, surfaces: np.ndarray, throttle: float | np.ndarray) -> SensorFrame:
        """Apply the surface commands [rad] (16,) and throttle (0..1) and advance one frame."""
        self._set_inputs(surfaces, throttle)
        if self.has_output:
            self._publish_surface_norms()
        if not self._fdm.run():
            raise HarnessError(f"JSBSim stopped at t={self.time:.3f} s")
        return self.frame()

    def frame(self) -> SensorFrame:
        """The sensor frame of the current state (SI); psi unwrapped from the initial heading
        (continuous through north, so the link's quaternion does not flip sign either)."""
        fast = fast_paths.frame  # the same reads and arithmetic from C, unless it declines
        if fast is not None:
            frame = fast.sensor_frame(self._sensor_getters, self._mass, self._psi, SensorFrame,
                                      FT, _TWO_PI)
            if frame is not None:
                self._psi = frame.psi
                return frame
        (t, p, q, r, alpha, beta, vt, u, v, w, phi, theta, psi, fx, fy, fz, h) = [
            get() for get in self._sensor_getters]
        m = self._mass()  # slug; lbf/slug = ft/s^2
        # JSBSim wraps psi to [0, 2 pi): keep it continuous (a NaN psi stays NaN, for the
        # run's non-finite checks to end it, instead of failing in round())
        if self._psi is not None and math.isfinite(self._psi - psi):
            psi += _TWO_PI * round((self._psi - psi) / _TWO_PI)
        self._psi = psi
        return SensorFrame(t, p, q, r, alpha, beta, vt * FT, u * FT, v * FT, w * FT, phi, theta,
                           psi, fx / m * FT, fy / m * FT, fz / m * FT, h * FT)

    # ------------------------------------------------------------------ equations of motion

    def derivatives(self, state: AircraftState, surfaces: np.ndarray,
                    throttle: float | np.ndarray) -> np.ndarray:
        """State derivative (10,) in SI at `state`, surfaces at the given positions [rad].

        Order: u v w p q r phi theta psi h (STATE_NAMES). Engines at steady state for the
        throttle (the spool lag is not part of the rigid-body state).
        """
        self.initialize(state, surfaces, throttle)
        f = self._fdm
        udot = f["accelerations/udot-ft_sec2"] * FT
        vdot = f["accelerations/vdot-ft_sec2"] * FT
        wdot = f["accelerations/wdot-ft_sec2"] * FT
        pdot = f["accelerations/pdot-rad_sec2"]
        qdot = f["accelerations/qdot-rad_sec2"]
        rdot = f["accelerations/rdot-rad_sec2"]
        return np.concatenate([[udot, vdot, wdot, pdot, qdot, rdot],
                               euler_kinematics(state)])


# A JSBSim initialisation file (format 2) giving the IC object the state a new FDM starts
# from (`T2Sim.reset`): at the ECEF point (semimajor axis of JSBSim's WGS84 ellipsoid, 0, 0),
# i.e. latitude, longitude and altitude 0, level attitude, at rest. Package data: read in
# place, never written.
AS_LOADED_IC = Path(__file__).with_name("as_loaded_ic.xml")

_worker = threading.local()
_handed: list[T2Sim] = []  # an instance no thread uses (`hand_over`), for `reused_sim`
_handed_lock = threading.Lock()

def reused_sim() -> T2Sim:
    """This thread's T2 (the repo's model at 200 Hz), `reset` to the model as loaded: one
    JSBSim load per worker instead of one per run. The instance is shared: a caller keeps it
    only until it asks for the next one. A thread's first call takes the instance handed
    over (`hand_over`) if there is one."""
    sim = getattr(_worker, "sim", None)
    if sim is None:
        with _handed_lock:
            sim = _handed.pop() if _handed else None
        if sim is None:
            sim = T2Sim()
        else:
            sim.reset()
        _worker.sim = sim
    else:
        sim.reset()
    return sim


def hand_over(sim: T2Sim) -> None:
    """Give `sim`, which its caller does not use again, to the next thread whose
    `reused_sim` has none yet (the condition's trim hands its instance to the first run, which
    saves it a JSBSim load). At most one is kept, and only what
    `reused_sim` would load: the repo's model at 200 Hz, with no output directive."""
    if (sim.aircraft_dir, sim.model, sim.dt, sim.has_output) != (AIRCRAFT_ROOT, T2_MODEL_NAME,
                                                                FRAME_DT, False):
        return
    with _handed_lock:
        if not _handed:
            _handed.append(sim)


def euler_kinematics(s: AircraftState) -> np.ndarray:
    """phi_dot, theta_dot, psi_dot [rad/s] and h_dot [m/s] of a flat-earth rigid body."""
    sphi, cphi = math.sin(s.phi), math.cos(s.phi)
    sth, cth = math.sin(s.theta), math.cos(s.theta)
    phid = s.p + (s.q * sphi + s.r * cphi) * math.tan(s.theta)
    thetad = s.q * cphi - s.r * sphi
    psid = (s.q * sphi + s.r * cphi) / cth
    hdot = s.u * sth - s.v * sphi * cth - s.w * cphi * cth
    return np.array([phid, thetad, psid, hdot])


@cache
def _rpm_table() -> tuple[np.ndarray, np.ndarray]:
    """NASA's throttle % -> RPM % table, as generated into the model parameters."""
    eng = model_params()["engines"]
    return np.array(eng["thrust_table_throttle_pct"]), np.array(eng["thrust_table_rpm_pct"])


class _silenced_stdout:
    """JSBSim prints its banner from C++ on fd 1; keep stdout clean for --json users."""

    def __enter__(self) -> None:
        self._saved = os.dup(1)
        self._null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self._null, 1)

    def __exit__(self, *exc: object) -> None:
        os.dup2(self._saved, 1)
        os.close(self._saved)
        os.close(self._null)
