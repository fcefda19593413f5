"""The recorded columns, in one place: name, unit and meaning, and the Parquet writer that
puts them into the file's schema (`pyarrow.parquet.read_schema(f).field(name).metadata`
holds ``unit`` and ``description``; the schema metadata ``conventions`` the frames).

Run time history (`time_history.parquet` of `harness run`, one row a frame; SI, radians):

==========================  ========  ====================================================
``t``                       s         sim time of the frame
``p q r``                   rad/s     true body rates (roll, pitch, yaw)
``alpha beta``              rad       angle of attack, sideslip
``V``                       m/s       true airspeed
``u v w``                   m/s       body-axis velocity
``phi theta``               rad       bank, pitch attitude (3-2-1 Euler)
``psi``                     rad       heading, UNWRAPPED: continuous through north (a turn
                                      of 370 deg reads 6.46 rad, not 0.17)
``ax ay az``                m/s^2     body-axis specific force (az ~ -g in level flight)
``h``                       m         altitude above sea level
``p_cmd q_cmd r_cmd``       rad/s     pilot rate commands (the card's inputs)
``p_meas q_meas r_meas``    rad/s     the rates sent down the link (sensor noise and bias)
``p_ref q_ref r_ref``       rad/s     reference-model rates of the law
``<seg>_cmd``               rad       surface command received over the link, per segment
``<seg>_applied``           rad       command after injected latency and feedback faults
``<seg>_pos``               rad       actual surface position (actuator output)
``u_ad_<channel>``          rad       adaptive element's share of the channel command
``oms_<ch>``                rad       plant-input OMS of excitation channel ch (card)
``u_law_<ch>``              rad       law's command on ch before the OMS (from trim)
``u_plant_<ch>``            rad       command on ch after the OMS (from trim)
``pdot qdot rdot``          rad/s^2   body angular acceleration of the frame (OMS runs)
``p_aero q_aero r_aero``    rad/s     body rate relative to the air the aero used (OMS runs)
``w_norm k1e_norm k2e_norm``  1       Frobenius norms of the adaptive weights (seed units)
``fault_active``            bool      a card fault is active in this frame
``fault_latency_max_s``     s         largest injected input latency
``fault_cm_alpha_fraction``  1        C_m_alpha change as a fraction of nominal
``fault_cl_p_increment``    1         C_l_p increment (per p b / 2V)
``fault_damage_case``       int       NASA damage case (0: none)
``fault_surfaces_failed``   count     segments with lost effectiveness or stuck
``stick_x stick_y stick_r``  1/1000  a ground station's MANUAL_CONTROL pitch, roll, rudder
                                      axes as received (-1000..1000; NaN before the first)
``stick_z``                 1/1000    its throttle axis (recorded, flies nothing)
``stick_frame``             frame     frame the stick packet in effect arrived in (-1: none)
``stick_live``              bool      the stick is live (not silent past the limit)
``p_stick q_stick r_stick``  rad/s    body-rate commands from the stick
``link_<dir>_age``          frames    age of the sample the receiver holds (link faults)
``link_<dir>_lost``         bool      this frame's sample was lost on the link
``link_<dir>_duplicated``   bool      this frame's datagram was sent twice
==========================  ========  ====================================================

`harness.flight.closed_loop.FlightResult.save` writes the measurement fields under their codec
names and ``surface_<i>`` (rad, segment i of `harness.aircraft.sim.SEGMENTS`). The campaign's
`runs.parquet` holds each run's metrics under their dotted paths in report units
(`harness.flight.metrics.metric_unit`: deg/s, s) and the dispersion values under their card names.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pandas as pd

CONVENTIONS = {
    "units": "SI and radians unless a column's unit says otherwise",
    "body_axes": "x forward, y right wing, z down",
    "earth_axes": "NED (north, east, down), flat earth",
    "euler": "3-2-1 (psi, then theta, then phi), body relative to NED",
    "heading": "psi unwrapped: continuous, not wrapped to [0, 2 pi)",
    "surfaces": "harness.aircraft.surfaces: elevator, ailerons and flaps + trailing edge down, "
                "rudder + trailing edge left, spoilers + up",
}

_SEGMENT = r"(elevator|aileron|rudder|spoiler|flap)_[a-z_]+"
_HISTORY: tuple[tuple[str, str, str], ...] = (
    (r"t", "s", "sim time of the frame"),
    (r"[pqr]", "rad/s", "true body rate"),
    (r"alpha|beta", "rad", "angle of attack / sideslip"),
    (r"V", "m/s", "true airspeed"),
    (r"[uvw]", "m/s", "body-axis velocity"),
    (r"phi|theta", "rad", "bank / pitch attitude (3-2-1 Euler)"),
    (r"psi", "rad", "heading, unwrapped (continuous through north)"),
    (r"a[xyz]", "m/s^2", "body-axis specific force"),
    (r"h", "m", "altitude above sea level"),
    (r"[pqr]_cmd", "rad/s", "pilot rate command"),
    (r"[pqr]_meas", "rad/s", "rate sent down the link (with sensor noise and bias)"),
    (r"[pqr]_ref", "rad/s", "reference-model rate"),
    (_SEGMENT + r"_cmd", "rad", "surface command received over the link"),
    (_SEGMENT + r"_applied", "rad", "surface command after injected latency and feedback"),
    (_SEGMENT + r"_pos", "rad", "actual surface position"),
    (r"surface_\d+", "rad",
     "surface command applied to segment i of harness.aircraft.sim.SEGMENTS"),
    (r"u_ad_.+", "rad", "adaptive element's share of the channel command"),
    (r"oms_.+", "rad", "plant-input OMS on the excitation channel (added after the law)"),
    (r"u_law_.+", "rad", "law's command on the excitation channel before the OMS, from trim"),
    (r"[pqr]dot", "rad/s^2", "body angular acceleration JSBSim computed in the frame"),
    (r"[pqr]_aero", "rad/s",
     "body rate relative to the air mass the aero model used in the frame (rate minus the "
     "rotational turbulence; simulation truth, not measurable in flight)"),
    (r"u_plant_.+", "rad", "command on the excitation channel after the OMS, from trim"),
    (r"w_norm|k1e_norm|k2e_norm", "1", "Frobenius norm of adaptive weights (seed units)"),
    (r"fault_active", "bool", "a card fault is active"),
    (r"fault_latency_max_s", "s", "largest injected input latency"),
    (r"fault_cm_alpha_fraction", "1", "C_m_alpha change, fraction of nominal"),
    (r"fault_cl_p_increment", "1", "C_l_p increment"),
    (r"fault_damage_case", "int", "NASA damage case (0: none)"),
    (r"fault_surfaces_failed", "count", "segments with lost effectiveness or stuck"),
    # a ground station's stick (harness.flight.pilot.STICK_COLUMNS): MANUAL_CONTROL's axes
    # as received (NaN before the first packet), and the rate commands it flew
    (r"stick_[xy]", "1/1000",
     "MANUAL_CONTROL stick axis as received, -1000..1000 (x pitch -> q, y roll -> p)"),
    (r"stick_z", "1/1000", "MANUAL_CONTROL throttle axis as received (recorded, flies nothing)"),
    (r"stick_r", "1/1000", "MANUAL_CONTROL rudder axis as received, -1000..1000 (-> r)"),
    (r"stick_frame", "frame", "frame the stick packet in effect arrived in (-1: none yet)"),
    (r"stick_live", "bool", "the stick is live (a packet within the silence limit)"),
    (r"[pqr]_stick", "rad/s", "body-rate command from the stick (summed with the card's inputs)"),
    (r"link_(downlink|uplink)_age", "frames",
     "age of the sample the link's receiver holds (0: this frame's own)"),
    (r"link_(downlink|uplink)_lost", "bool", "this frame's sample was lost on the link"),
    (r"link_(downlink|uplink)_duplicated", "bool", "this frame's datagram was sent twice"),
)
_COMPILED = tuple((re.compile(p), u, d) for p, u, d in _HISTORY)


def history_column(name: str) -> tuple[str, str] | None:
    """(unit, description) of a time-history column, None if it is not a documented one."""
    for pattern, unit, description in _COMPILED:
        if pattern.fullmatch(name):
            return unit, description
    return None


_NAMED_UNITS = (("_deg_s", "deg/s"), ("_ft_s", "ft/s"), ("_deg", "deg"), ("_ft", "ft"),
                ("_kt", "kt"), ("_s", "s"), ("_scale", "1"), ("_fraction", "1"))


def unit_in_name(name: str) -> str | None:
    """The unit a card-boundary name carries in its suffix ('initial_q_deg_s' -> 'deg/s')."""
    return next((unit for suffix, unit in _NAMED_UNITS if name.endswith(suffix)), None)


def write_parquet(frame: pd.DataFrame, path: str | Path,
                  describe: Callable[[str], tuple[str, str] | None] = history_column) -> Path:
    """Write `frame` (no index) with each column's ``unit`` and ``description`` (from
    `describe`; "unknown" if it has none) as Parquet field metadata and CONVENTIONS as schema
    metadata. pandas reads it back unchanged."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False, nthreads=1)  # no Arrow pool
    fields = []
    for field in table.schema:
        unit, description = describe(field.name) or ("unknown", "")
        fields.append(field.with_metadata({"unit": unit, "description": description}))
    metadata = dict(table.schema.metadata or {})
    metadata[b"conventions"] = json.dumps(CONVENTIONS).encode()
    table = table.cast(pa.schema(fields, metadata=metadata))
    pq.write_table(table, path)
    return Path(path)
