"""Generate the JSBSim model of the NASA AirSTAR T2 from NASA's GTM_DesignSim data.

Reads ``t2_aero.npz`` and ``t2_params.toml`` (see the README beside them) and writes
``aircraft/gtm_t2/``: the aircraft XML, the flight-control and engine systems, and a JSON copy
of the parameters the harness needs at run time. The output is a pure function of the inputs
(deterministic formatting), so a test can check that the committed files match.

Conventions (NASA's, from the data README):
- aero tables are body-axis coefficients [CX CY CZ Cl Cm Cn] (CX forward, CZ down), angles in
  degrees, moments about the 25 % MAC reference point;
- positions are in NASA's ARS (x forward, z down, inches); JSBSim's structural frame is x aft,
  z up, so x_s = -x, z_s = -z;
- the left aileron, left spoilers and positive rudder are mirror images of the tables given:
  CY, Cl, Cn change sign and beta becomes -beta.

Wired as NASA's T2 simulation wires it (GTM_DesignSim v1308 gtm_design/gtm_design.slx; each
number in `AERO_WIRING` with its block path, copied into the model's descriptions and into
t2_params.json ``aero_wiring``): per-panel spoiler fractions, per-segment rudder fractions,
the elevator segments' roll/yaw coupling, and the damage cases' rate-derivative increment on
CY only.

Stated modelling assumptions (not in NASA's data, chosen here):
- the rotary-balance table ``dC6_w`` is not used: for single-axis perturbations NASA's blend
  reduces to the forced-oscillation tables ``dC3_p/q/r``;
- the gear-down shift of cg and inertia (0.03 in, 0.18 in; < 1 % of Ixx) is neglected;
- ram drag acts along each engine's thrust axis (net thrust = table thrust - ram drag);
- a damage case's mass, cg and inertia changes are made exactly with point masses switched on
  by the damage property (one at the removed part's centroid plus zero-mass, zero-moment
  triplets that add the residual second moment).
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.core import jsonio

G0_FT_S2 = 32.174049
LB_TO_SLUG = 1.0 / G0_FT_S2
COEFFS = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
AXES = ("X", "Y", "Z", "ROLL", "PITCH", "YAW")
MIRROR = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # sign change of a mirrored surface
ATTRIBUTION = (
    "Derived from NASA GTM_DesignSim v1308 (NASA Langley, LAR-17625-1, NASA Open Source "
    "Agreement 1.3): Polynominal Fit Aero database (unlimited distribution), Version 0.2 "
    "with damage."
)


@dataclass(frozen=True)
class Segment:
    """One independently commanded control-surface segment of the T2."""

    name: str  # harness name, e.g. "elevator_lo"
    group: str  # t2_params.toml actuator group, e.g. "elevator"
    label: str  # NASA's segment label, e.g. "left outboard"
    min_deg: float
    max_deg: float


# Order is the harness's surface-command vector order (harness.aircraft.sim.SEGMENTS).
_SEGMENT_KEYS: tuple[tuple[str, str, str], ...] = (
    ("elevator_lo", "elevator", "left outboard"),
    ("elevator_li", "elevator", "left inboard"),
    ("elevator_ri", "elevator", "right inboard"),
    ("elevator_ro", "elevator", "right outboard"),
    ("aileron_l", "aileron", "left"),
    ("aileron_r", "aileron", "right"),
    ("rudder_u", "rudder", "upper"),
    ("rudder_l", "rudder", "lower"),
    ("spoiler_ib_l", "spoiler_inboard", "left"),
    ("spoiler_ob_l", "spoiler_outboard", "left"),
    ("spoiler_ib_r", "spoiler_inboard", "right"),
    ("spoiler_ob_r", "spoiler_outboard", "right"),
    ("flap_lo", "flap", "left outboard"),
    ("flap_li", "flap", "left inboard"),
    ("flap_ri", "flap", "right inboard"),
    ("flap_ro", "flap", "right outboard"),
)
_FLAP_TABLE = {"flap_lo": "flaplob", "flap_li": "flaplib", "flap_ri": "flaprib",
               "flap_ro": "flaprob"}
# NASA's "surfaces_lost" labels of the damage cases -> harness segment names.
_LOST_LABELS = {
    "rudder upper": ("rudder_u",),
    "rudder lower": ("rudder_l",),
    "flap left outboard": ("flap_lo",),
    "aileron left": ("aileron_l",),
    "elevator left outboard": ("elevator_lo",),
    "elevator left inboard": ("elevator_li",),
    "stabilizer": (),  # ground-set on T2 (stab = 0): nothing to command
}


def _num(v: float) -> str:
    """Deterministic, compact number formatting for the XML."""
    v = float(v)
    if v == 0.0:
        return "0"
    return f"{v:.8g}"


def _vec(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


# --------------------------------------------------------------------------- XML helpers


def _table1d(var: str, bps: Sequence[float], data: Sequence[float], indent: str) -> str:
    rows = "\n".join(f"{indent}    {_num(b)} {_num(d)}" for b, d in zip(bps, data, strict=True))
    return (
        f"{indent}<table>\n{indent}  <independentVar lookup=\"row\">{var}</independentVar>\n"
        f"{indent}  <tableData>\n{rows}\n{indent}  </tableData>\n{indent}</table>"
    )


def _table2d_body(rows: Sequence[float], cols: Sequence[float], data: np.ndarray, ind: str) -> str:
    lines = [f"{ind}    " + " ".join(_num(c) for c in cols)]
    for r, row in zip(rows, data, strict=True):
        lines.append(f"{ind}    {_num(r)} " + " ".join(_num(v) for v in row))
    return "\n".join(lines)


def _table2d(rvar: str, cvar: str, rows, cols, data: np.ndarray, indent: str) -> str:
    return (
        f"{indent}<table>\n"
        f"{indent}  <independentVar lookup=\"row\">{rvar}</independentVar>\n"
        f"{indent}  <independentVar lookup=\"column\">{cvar}</independentVar>\n"
        f"{indent}  <tableData>\n{_table2d_body(rows, cols, data, indent)}\n"
        f"{indent}  </tableData>\n{indent}</table>"
    )


def _table3d(rvar: str, cvar: str, tvar: str, rows, cols, tabs, data: np.ndarray,
             indent: str) -> str:
    """data[row, col, tab]."""
    parts = [
        f"{indent}<table>",
        f"{indent}  <independentVar lookup=\"row\">{rvar}</independentVar>",
        f"{indent}  <independentVar lookup=\"column\">{cvar}</independentVar>",
        f"{indent}  <independentVar lookup=\"table\">{tvar}</independentVar>",
    ]
    for k, t in enumerate(tabs):
        parts.append(f"{indent}  <tableData breakPoint=\"{_num(t)}\">")
        parts.append(_table2d_body(rows, cols, data[:, :, k], indent))
        parts.append(f"{indent}  </tableData>")
    parts.append(f"{indent}</table>")
    return "\n".join(parts)


def _location(name: str | None, p: Sequence[float]) -> str:
    """A JSBSim <location> in inches (structural frame)."""
    attr = f' name="{name}"' if name else ""
    return (f'<location{attr} unit="IN"><x>{_num(p[0])}</x><y>{_num(p[1])}</y>'
            f"<z>{_num(p[2])}</z></location>")


def _function(name: str, description: str, body: str, indent: str = "      ") -> str:
    return (
        f"{indent}<function name=\"{name}\">\n{indent}  <description>{description}</description>\n"
        f"{body}\n{indent}</function>"
    )


def _product(factors: Sequence[str], indent: str) -> str:
    """factors: property names, or pre-formatted XML elements (starting with '<')."""
    inner = []
    for f in factors:
        if f.lstrip().startswith("<"):
            inner.append(f)
        else:
            inner.append(f"{indent}  <property>{f}</property>" if not _is_number(f) else
                         f"{indent}  <value>{f}</value>")
    return f"{indent}<product>\n" + "\n".join(inner) + f"\n{indent}</product>"


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class SourceData:
    aero: dict[str, np.ndarray]
    params: dict
    version: str

    @classmethod
    def load(cls, data_dir: Path) -> SourceData:
        with np.load(data_dir / "t2_aero.npz") as z:
            aero = {k: np.array(z[k], dtype=float) for k in z.files}
        with open(data_dir / "t2_params.toml", "rb") as f:
            params = tomllib.load(f)
        index = json.loads((data_dir / "t2_aero_index.json").read_text())
        return cls(aero=aero, params=params, version=str(index.get("version", "")))


def segments(params: dict) -> tuple[Segment, ...]:
    act = params["actuators"]
    out = []
    for name, group, label in _SEGMENT_KEYS:
        g = act[group]
        if label not in g["segments"]:
            raise ValueError(f"t2_params.toml: actuator group {group!r} has no segment {label!r}")
        out.append(Segment(name, group, label, float(g["min"]), float(g["max"])))
    return tuple(out)


def _ars_to_structural_in(p: Sequence[float]) -> tuple[float, float, float]:
    """NASA ARS (x fwd, z down) -> JSBSim structural frame (x aft, z up); inches."""
    return (-float(p[0]), float(p[1]), -float(p[2]))


# --------------------------------------------------------------------------- geometry & mass


@dataclass(frozen=True)
class MassGeometry:
    S_ft2: float
    b_ft: float
    cbar_ft: float
    cg_in: tuple[float, float, float]  # structural
    aero_rp_in: tuple[float, float, float]  # structural
    weight_lb: float
    ixx: float
    iyy: float
    izz: float
    ixz: float  # NASA's Ixz (tensor element -Ixz), body axes
    ixy: float
    iyz: float


def mass_geometry(params: dict) -> MassGeometry:
    g, m = params["geometry"], params["mass"]
    le, c = g["le_mac_ft"], g["cbar_ft"]
    cg_ars_ft = (-(le + g["cg_mac_fraction"] * c), g["cg_y_ft"], g["cg_z_ft"])
    rp_ars_ft = (-(le + g["ref_mac_fraction"] * c), 0.0, g["ref_z_ft"])
    return MassGeometry(
        S_ft2=g["S_ft2"], b_ft=g["b_ft"], cbar_ft=c,
        cg_in=_ars_to_structural_in([12.0 * v for v in cg_ars_ft]),
        aero_rp_in=_ars_to_structural_in([12.0 * v for v in rp_ars_ft]),
        weight_lb=m["gross_weight_lb"],
        ixx=m["Ixx"], iyy=m["Iyy"], izz=m["Izz"], ixz=m["Ixz"], ixy=m["Ixy"], iyz=m["Iyz"],
    )


def nasa_inertia_tensor(ixx, iyy, izz, ixz, iyz, ixy) -> np.ndarray:
    """NASA builds the tensor as [Ixx -Ixy -Ixz; -Ixy Iyy -Iyz; -Ixz -Iyz Izz] (body axes)."""
    return np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]])


def _parallel(r: np.ndarray) -> np.ndarray:
    """Parallel-axis tensor |r|^2 I - r r^T (per unit mass), r in ft."""
    return float(r @ r) * np.eye(3) - np.outer(r, r)


@dataclass(frozen=True)
class PointMass:
    name: str
    weight_lb: float
    location_in: tuple[float, float, float]  # structural


def damage_point_masses(params: dict, mg: MassGeometry) -> list[list[PointMass]]:
    """Per damage case, point masses that make NASA's weight, cg and inertia change exact.

    JSBSim computes J about the current cg as the base tensor plus parallel-axis terms of the
    empty weight and every point mass. One point mass of dweight at the removed part's centroid
    gives the weight and cg change; the rest of NASA's inertia change is added by triplets
    (+mu at c + a e, +mu at c - a e, -2 mu at c) along the eigenvectors e of the residual second
    moment, which add no weight and no first moment.
    """
    m0 = mg.weight_lb * LB_TO_SLUG
    # body-axis positions (x fwd, y right, z down) in ft, relative to nothing in particular
    cg0 = _struct_to_body_ft(mg.cg_in)
    out: list[list[PointMass]] = []
    for k, case in enumerate(params["damage"]):
        dm = case["dweight_lb"] * LB_TO_SLUG
        dcg = np.array(case["dcg_in"], dtype=float) / 12.0  # ARS == body axes directions
        cg1 = cg0 + dcg
        x = ((m0 + dm) * cg1 - m0 * cg0) / dm  # centroid of the removed part
        dIxx, dIyy, dIzz, dIxz, dIyz, dIxy = case["dinertia"]
        dJ = nasa_inertia_tensor(dIxx, dIyy, dIzz, dIxz, dIyz, dIxy)
        residual = dJ - m0 * _parallel(cg0 - cg1) - dm * _parallel(x - cg1)
        second = np.trace(residual) / 2.0 * np.eye(3) - residual  # sum mu r r^T wanted
        lam, vec = np.linalg.eigh(second)
        arm = 1.0  # ft
        pms = [PointMass(f"damage{k + 1}-removed", case["dweight_lb"], _body_ft_to_struct_in(x))]
        centre_mu = 0.0
        for j in range(3):
            mu = lam[j] / (2.0 * arm**2)  # slug; two masses of mu at +-arm along e_j
            for s, tag in ((1.0, "p"), (-1.0, "m")):
                pms.append(PointMass(f"damage{k + 1}-residual{j}{tag}", mu / LB_TO_SLUG,
                                     _body_ft_to_struct_in(cg1 + s * arm * vec[:, j])))
            centre_mu -= 2.0 * mu
        pms.append(PointMass(f"damage{k + 1}-residual-centre", centre_mu / LB_TO_SLUG,
                             _body_ft_to_struct_in(cg1)))
        out.append(pms)
    return out


def _struct_to_body_ft(p_in: Sequence[float]) -> np.ndarray:
    return np.array([-p_in[0], p_in[1], -p_in[2]], dtype=float) / 12.0


def _body_ft_to_struct_in(p_ft: np.ndarray) -> tuple[float, float, float]:
    return (-12.0 * float(p_ft[0]), 12.0 * float(p_ft[1]), -12.0 * float(p_ft[2]))


# --------------------------------------------------------------------------- NASA's wiring

SLX = "GTM_DesignSim v1308 gtm_design/gtm_design.slx"
_CS = "gtm_design/GTM_T2/Aero/Control Surfaces"
_DAMAGE_INC = ("gtm_design/GTM_T2/Aero/Dynamic Derviatives/Forced Oscillation with Damage "
               "Increments")


@dataclass(frozen=True)
class Wired:
    """One number of NASA's aero wiring and the Simulink block it is read from."""

    value: tuple[float, ...]
    block: str
    meaning: str


# The fractions are per coefficient [CX CY CZ Cl Cm Cn] of the surface's table; a panel's (or
# segment's) contribution is fraction x table at its own deflection (mirrored on the left).
AERO_WIRING: dict[str, Wired] = {
    "spoiler_ib": Wired((0.45, 0.45, 0.45, 0.26, 0.45, 0.26),
                        f"{_CS}/Spoilers/Gains1 (right), Gains2 (left): mask 'gains'",
                        "inboard spoiler panel's fraction of dC6_spo"),
    "spoiler_ob": Wired((0.55, 0.55, 0.55, 0.74, 0.55, 0.74),
                        f"{_CS}/Spoilers/Gains4 (right), Gains3 (left): mask 'gains'",
                        "outboard spoiler panel's fraction of dC6_spo"),
    "rudder_u": Wired((0.5, 0.5, 0.5, 0.67, 0.67, 0.5),
                      f"{_CS}/Rudder/Gains (Upper Rudder): mask 'gains'",
                      "upper rudder segment's fraction of dC6_rud"),
    "rudder_l": Wired((0.5, 0.5, 0.5, 0.33, 0.33, 0.5),
                      f"{_CS}/Rudder/Gains1 (Lower Rudder): mask 'gains'",
                      "lower rudder segment's fraction of dC6_rud"),
    # RollYaw Coupling: Kc = eye(6), Kc(4,3) = arm, Kc(6,1) = -arm on the segment's increment
    # 0.25 (dC3_ele(elev) - dC3_ele(0)): Cl += arm CZ, Cn -= arm CX (arm = y/b, right +).
    "elevator_lo": Wired((-0.07,), f"{_CS}/Elevator/Stab1/RollYaw Coupling LOB: mask 'arm'",
                         "spanwise arm y/b of the left outboard elevator"),
    "elevator_li": Wired((-0.03,), f"{_CS}/Elevator/Stab1/RollYaw Coupling LIB: mask 'arm'",
                         "spanwise arm y/b of the left inboard elevator"),
    "elevator_ri": Wired((0.03,), f"{_CS}/Elevator/Stab1/RollYaw Coupling RIB: mask 'arm'",
                         "spanwise arm y/b of the right inboard elevator"),
    "elevator_ro": Wired((0.07,), f"{_CS}/Elevator/Stab1/RollYaw Coupling ROB: mask 'arm'",
                         "spanwise arm y/b of the right outboard elevator"),
    # 1 where NASA applies dC6_damage.ddinc: table squeeze(ddinc.data(:,:,:,2)) (CY) through
    # 'Assignment to CY'; the Cl_q increments of cases 5 and 6 (which NASA's damage
    # descriptions list) are not wired in NASA's simulation, so not here.
    "damage_rate_increment": Wired(
        (0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
        f"{_DAMAGE_INC}/Damage Effects-Increments/CY derivative increment due to rates and "
        f"{_DAMAGE_INC}/Assignment to CY",
        "coefficients [CX CY CZ Cl Cm Cn] that receive the ddinc rate-derivative increments"),
}


def _cite(key: str) -> str:
    """The block a wired number comes from, for the XML descriptions."""
    return f"{SLX}: {AERO_WIRING[key].block}"


# --------------------------------------------------------------------------- aerodynamics


def _seg_deg(seg: str) -> str:
    """Effective deflection seen by the aero model (after effectiveness and damage), deg."""
    return f"aero/surface/{seg}-deg"


def _aero_xml(src: SourceData, segs: Sequence[Segment]) -> str:
    a = src.aero
    ind = "      "
    alpha, beta = "aero/alpha-deg", "aero/beta-deg"
    beta_m = "aero/beta-mirror-deg"
    contributions: dict[str, list[str]] = {ax: [] for ax in AXES}

    def coeff_fn(axis_i: int, name: str, desc: str, coeff_xml: str) -> None:
        ax = AXES[axis_i]
        ref = {"ROLL": "metrics/bw-ft", "PITCH": "metrics/cbarw-ft", "YAW": "metrics/bw-ft"}
        factors = ["aero/qbar-psf", "metrics/Sw-sqft"]
        if ax in ref:
            factors.append(ref[ax])
        factors.append(coeff_xml)
        body = _product(factors, ind + "  ")
        contributions[ax].append(_function(f"aero/{ax.lower()}/{name}", desc, body, ind))

    bas_a, bas_b = a["C6_bas/alpha"], a["C6_bas/beta"]
    for i, c in enumerate(COEFFS):
        coeff_fn(i, f"{c}_basic", f"{c} clean airframe, C6_bas(alpha, beta)",
                 _table2d(alpha, beta, bas_a, bas_b, a["C6_bas/data"][:, :, i], ind + "    "))

    # elevator: one segment is 0.25 x dC3_ele at stab = 0; outputs [CX CZ Cm]. NASA adds
    # 0.25 (dC3_ele(elev) - dC3_ele(0)) per segment to dC3_ele(0) (Elevator/Stab1); with
    # dC3_ele(0) = 0 that is 0.25 dC3_ele(elev) per segment, also when a segment is lost.
    stab = list(a["dC3_ele/stab"]).index(0.0)
    ele = a["dC3_ele/data"][:, :, stab, :, :]  # alpha x beta x elev x 3
    if np.any(ele[:, :, list(a["dC3_ele/elev"]).index(0.0), :] != 0.0):
        raise ValueError("dC3_ele is non-zero at elev = 0: extend the generator (NASA adds it "
                         "once, as Elevator/Stab1's 'Stab' output, which damage case 6 zeroes)")
    for seg in (s.name for s in segs if s.group == "elevator"):
        for j, i in enumerate((0, 2, 4)):
            t = _table3d(alpha, beta, _seg_deg(seg), a["dC3_ele/alpha"], a["dC3_ele/beta"],
                         a["dC3_ele/elev"], 0.25 * ele[:, :, :, j], ind + "    ")
            coeff_fn(i, f"{COEFFS[i]}_{seg}", f"{COEFFS[i]} of {seg}: 0.25 dC3_ele(stab=0)", t)
        # roll/yaw coupling of the segment's force: Cl = arm CZ, Cn = -arm CX
        arm = AERO_WIRING[seg].value[0]
        for i, j, k in ((3, 1, arm), (5, 0, -arm)):
            t = _table3d(alpha, beta, _seg_deg(seg), a["dC3_ele/alpha"], a["dC3_ele/beta"],
                         a["dC3_ele/elev"], 0.25 * k * ele[:, :, :, j], ind + "    ")
            src = "arm x CZ" if i == 3 else "-arm x CX"
            coeff_fn(i, f"{COEFFS[i]}_{seg}", f"{COEFFS[i]} of {seg}: {src} of 0.25 dC3_ele "
                     f"(stab=0), arm = {_num(arm)} ({_cite(seg)})", t)

    # ailerons: the table is the RIGHT aileron; the left one is mirrored
    for seg, mirror in (("aileron_r", False), ("aileron_l", True)):
        for i, c in enumerate(COEFFS):
            sgn = MIRROR[i] if mirror else 1.0
            t = _table3d(alpha, beta_m if mirror else beta, _seg_deg(seg), a["dC6_ail/alpha"],
                         a["dC6_ail/beta"], a["dC6_ail/ail"], sgn * a["dC6_ail/data"][:, :, :, i],
                         ind + "    ")
            coeff_fn(i, f"{c}_{seg}", f"{c} of {seg}" + (" (mirrored right-aileron table)"
                                                           if mirror else ""), t)

    # rudder segments: table for negative deflection; positive deflection mirrored; NASA's
    # fraction per segment and coefficient
    for seg in ("rudder_u", "rudder_l"):
        frac = AERO_WIRING[seg].value
        for i, c in enumerate(COEFFS):
            neg = _table3d(alpha, beta, f"aero/surface/{seg}-neg-deg", a["dC6_rud/alpha"],
                           a["dC6_rud/beta"], a["dC6_rud/rud"],
                           frac[i] * a["dC6_rud/data"][:, :, :, i], ind + "      ")
            pos = _table3d(alpha, beta_m, f"aero/surface/{seg}-pos-mirror-deg", a["dC6_rud/alpha"],
                           a["dC6_rud/beta"], a["dC6_rud/rud"],
                           frac[i] * MIRROR[i] * a["dC6_rud/data"][:, :, :, i], ind + "      ")
            coeff_fn(i, f"{c}_{seg}", f"{c} of {seg}: {_num(frac[i])} x dC6_rud, positive side "
                     f"mirrored ({_cite(seg)})", f"{ind}    <sum>\n{neg}\n{pos}\n{ind}    </sum>")

    # spoilers: the table is the RIGHT wing's spoiler; left mirrored; NASA's fraction per panel
    # and coefficient
    for seg in ("spoiler_ib_r", "spoiler_ob_r", "spoiler_ib_l", "spoiler_ob_l"):
        mirror = seg.endswith("_l")
        panel = seg[:-2]
        frac = AERO_WIRING[panel].value
        for i, c in enumerate(COEFFS):
            sgn = MIRROR[i] if mirror else 1.0
            t = _table3d(alpha, beta_m if mirror else beta, _seg_deg(seg), a["dC6_spo/alpha"],
                         a["dC6_spo/beta"], a["dC6_spo/spo"],
                         frac[i] * sgn * a["dC6_spo/data"][:, :, :, i], ind + "    ")
            coeff_fn(i, f"{c}_{seg}", f"{c} of {seg}: {_num(frac[i])} x dC6_spo" +
                     (", mirrored" if mirror else "") + f" ({_cite(panel)})", t)

    # flaps: linear control derivatives per degree, per segment
    for i, c in enumerate(COEFFS):
        terms = []
        for seg, key in _FLAP_TABLE.items():
            d = a[f"flaps/{key}"][i]
            if d != 0.0:
                terms.append(_product([_seg_deg(seg), _num(d)], ind + "      "))
        if terms:
            coeff_fn(i, f"{c}_flaps", f"{c} of the four flap segments (per-degree derivatives)",
                     f"{ind}    <sum>\n" + "\n".join(terms) + f"\n{ind}    </sum>")

    # landing gear: dC3_lgr [up, down] x [CX CZ Cm], blended by gear position
    for j, i in enumerate((0, 2, 4)):
        up, down = a["dC3_lgr/data"][:, 0, j], a["dC3_lgr/data"][:, 1, j]
        if np.any(up != 0.0):
            raise ValueError("dC3_lgr gear-up increments are non-zero: extend the generator")
        t = _table1d(alpha, a["dC3_lgr/alpha"], down, ind + "      ")
        coeff_fn(i, f"{COEFFS[i]}_gear", f"{COEFFS[i]} of the landing gear (dC3_lgr, x gear-pos)",
                 _product(["gear/gear-pos-norm", t], ind + "    "))

    if np.any(a["dC3_sym/data"] != 0.0):
        raise ValueError("dC3_sym (asymmetry) is non-zero in this database: extend the generator")

    # rate terms dC3_p/q/r (forced oscillation), with damage scale factors and increments
    cases = np.arange(0, 7, dtype=float)
    dds_a, ddi_a = a["dC6_damage/ddscale/alpha"], a["dC6_damage/ddinc/alpha"]
    ddscale = a["dC6_damage/ddscale/data"]  # alpha x case x [p q r] x 6
    ddinc = a["dC6_damage/ddinc/data"]
    rate_tables = (("p", "dC3_p", "phat", "aero/phat", (1, 3, 5)),
                   ("q", "dC3_q", "qhat", "aero/qhat", (0, 2, 4)),
                   ("r", "dC3_r", "rhat", "aero/rhat", (1, 3, 5)))
    for ai, (rate, tab, hat, hatprop, outs) in enumerate(rate_tables):
        for j, i in enumerate(outs):
            t = _table2d(alpha, hatprop, a[f"{tab}/alpha"], a[f"{tab}/{hat}"],
                         a[f"{tab}/data"][:, :, j], ind + "      ")
            scale = ddscale[:, :, ai, i]
            if np.any(scale != 1.0):
                sc = np.concatenate([np.ones((scale.shape[0], 1)), scale], axis=1)
                st = _table2d(alpha, "fault/damage-case", dds_a, cases, sc, ind + "      ")
                t = _product([st, t], ind + "    ")
            coeff_fn(i, f"{COEFFS[i]}_{rate}", f"{COEFFS[i]} rate term {tab}({hat})"
                     + (" x damage scale (ddscale)" if np.any(scale != 1.0) else ""), t)
    wired = AERO_WIRING["damage_rate_increment"].value
    for ai, (rate, _tab, _hat, hatprop, _outs) in enumerate(rate_tables):
        for i, c in enumerate(COEFFS):
            inc = ddinc[:, :, ai, i]
            if wired[i] and np.any(inc != 0.0):
                it = np.concatenate([np.zeros((inc.shape[0], 1)), inc], axis=1)
                t = _table2d(alpha, "fault/damage-case", ddi_a, cases, it, ind + "      ")
                coeff_fn(i, f"{c}_{rate}_damage", f"{c} damage rate-derivative increment "
                         f"(ddinc) x {rate}hat ({_cite('damage_rate_increment')})",
                         _product([hatprop, t], ind + "    "))

    # damage static increments: alpha x beta x case
    bas = a["dC6_damage/bas/data"]  # alpha x beta x case x 6
    for i, c in enumerate(COEFFS):
        d = np.concatenate([np.zeros(bas.shape[:2] + (1,)), bas[:, :, :, i]], axis=2)
        t = _table3d(alpha, beta, "fault/damage-case", a["dC6_damage/bas/alpha"],
                     a["dC6_damage/bas/beta"], cases, d, ind + "    ")
        coeff_fn(i, f"{c}_damage", f"{c} static damage increment (dC6_damage.bas)", t)

    # fault injection increments (documented in the file header)
    coeff_fn(4, "Cm_fault_dCm_alpha",
             "fault: dCm = fault/dCm_alpha * (alpha - fault/alpha_ref-rad)",
             f"{ind}    <product>\n{ind}      <property>fault/dCm_alpha</property>\n"
             f"{ind}      <difference>\n{ind}        <property>aero/alpha-rad</property>\n"
             f"{ind}        <property>fault/alpha_ref-rad</property>\n{ind}      </difference>\n"
             f"{ind}    </product>")
    coeff_fn(3, "Cl_fault_dCl_p", "fault: dCl = fault/dCl_p * p b/(2V)",
             _product(["fault/dCl_p", "aero/phat"], ind + "    "))

    # helper properties evaluated before the axes
    pre = [
        _function("aero/beta-mirror-deg", "-beta, for mirrored surfaces",
                  f"{ind}  <product>\n{ind}    <value>-1</value>\n"
                  f"{ind}    <property>aero/beta-deg</property>\n{ind}  </product>", ind),
    ]
    for rate, v, ref in (("p", "velocities/p-aero-rad_sec", "aero/bi2vel"),
                         ("q", "velocities/q-aero-rad_sec", "aero/ci2vel"),
                         ("r", "velocities/r-aero-rad_sec", "aero/bi2vel")):
        pre.append(_function(f"aero/{rate}hat", f"normalised rate {rate} (b or cbar)/(2V)",
                             _product([v, ref], ind + "  "), ind))

    axes_xml = []
    for ax in AXES:
        body = "\n".join(contributions[ax])
        axes_xml.append(f'    <axis name="{ax}">\n{body}\n    </axis>')
    body = "\n".join(pre + axes_xml)
    return f"  <aerodynamics>\n{body}\n  </aerodynamics>"


# --------------------------------------------------------------------------- systems


def _fcs_xml(params: dict, segs: Sequence[Segment], dt: float) -> str:
    """Per-segment command -> 10 ms delay -> 5 Hz actuator with rate and position limits."""
    act = params["actuators"]
    lag = 2.0 * math.pi * act["bandwidth_hz"]
    rate = math.radians(act["rate_limit_deg_s"])
    # JSBSim's ring buffer of N frames delays by N - 1 frames (measured, see the actuator test)
    delay_frames = round(act["command_delay_s"] / dt) + 1
    ind = "      "
    lost = {s.name: [0.0] * 7 for s in segs}
    for k, case in enumerate(params["damage"], start=1):
        for label in case["surfaces_lost"]:
            for seg in _LOST_LABELS[label]:
                lost[seg][k] = 1.0
    parts = []
    for s in segs:
        n = s.name
        parts.append(f"""    <channel name="{n}">
      <actuator name="fcs/{n}-actuator">
        <input>fcs/{n}-cmd-rad</input>
        <lag>{_num(lag)}</lag>
        <rate_limit>{_num(rate)}</rate_limit>
        <clipto>
          <min>{_num(math.radians(s.min_deg))}</min>
          <max>{_num(math.radians(s.max_deg))}</max>
        </clipto>
        <delay type="frames">{delay_frames}</delay>
        <output>fcs/{n}-actuator-rad</output>
      </actuator>
      <switch name="fcs/{n}-pos-rad">
        <default value="fcs/{n}-actuator-rad"/>
        <test value="fault/{n}/stuck-rad">
          fault/{n}/stuck GE 0.5
        </test>
      </switch>
    </channel>""")
    # effective deflections for the aero model: pos x effectiveness x (not lost), in degrees
    eff = []
    for s in segs:
        n = s.name
        t = _table1d("fault/damage-case", list(range(7)), [1.0 - v for v in lost[n]], ind + "  ")
        eff.append(f"""      <fcs_function name="{_seg_deg(n)}">
        <function>
          <product>
            <property>fcs/{n}-pos-rad</property>
            <value>{_num(math.degrees(1.0))}</value>
            <property>fault/{n}/effectiveness</property>
{t}
          </product>
        </function>
      </fcs_function>""")
    mirrored = []
    for n in ("rudder_u", "rudder_l"):
        mirrored.append(f"""      <fcs_function name="aero/surface/{n}-neg-deg">
        <function><min><property>{_seg_deg(n)}</property><value>0</value></min></function>
      </fcs_function>
      <fcs_function name="aero/surface/{n}-pos-mirror-deg">
        <function><min><product><value>-1</value><property>{_seg_deg(n)}</property></product><value>0</value></min></function>
      </fcs_function>""")
    gear = """    <channel name="gear">
      <kinematic name="gear/gear-control">
        <input>gear/gear-cmd-norm</input>
        <traverse>
          <setting><position>0</position><time>0</time></setting>
          <setting><position>1</position><time>2</time></setting>
        </traverse>
        <output>gear/gear-pos-norm</output>
      </kinematic>
    </channel>"""
    body = "\n".join(eff + mirrored)
    effch = f'    <channel name="effective deflections">\n{body}\n    </channel>'
    return "\n".join(parts) + "\n" + effch + "\n" + gear


def _declared_properties(segs: Sequence[Segment]) -> str:
    lines = [
        '    <property value="0">fault/damage-case</property>',
        '    <property value="0">fault/dCm_alpha</property>',
        '    <property value="0">fault/alpha_ref-rad</property>',
        '    <property value="0">fault/dCl_p</property>',
    ]
    for s in segs:
        lines.append(f'    <property value="0">fcs/{s.name}-cmd-rad</property>')
        lines.append(f'    <property value="1">fault/{s.name}/effectiveness</property>')
        lines.append(f'    <property value="0">fault/{s.name}/stuck</property>')
        lines.append(f'    <property value="0">fault/{s.name}/stuck-rad</property>')
    return "\n".join(lines)


def _damage_mass_channel(pms: list[list[PointMass]], first_index: int) -> str:
    """Switch each damage point mass on (its weight) only when its case is selected."""
    parts = ["    <channel name=\"damage mass properties\">"]
    idx = first_index
    for k, case_pms in enumerate(pms, start=1):
        for pm in case_pms:
            parts.append(f"""      <switch name="inertia/damage/pm{idx}-weight-lbs">
        <default value="0"/>
        <test value="{_num(pm.weight_lb)}">
          fault/damage-case EQ {k}
        </test>
        <output>inertia/pointmass-weight-lbs[{idx}]</output>
      </switch>""")
            idx += 1
    parts.append("    </channel>")
    return "\n".join(parts)


def _engine_xml(params: dict, dt: float) -> str:
    """JetCat P70 pair: 8 Hz ECU sample, spool dynamics on RPM %, thrust table, ram drag."""
    e = params["engines"]
    ecu_frames = max(1, round((1.0 / 8.0) / dt))
    ad, bd, cd = spool_discrete(dt)
    parts = []
    for i, side in enumerate(("left", "right")):
        p = f"propulsion/{side}"
        rpm_tab = _table1d(f"{p}/throttle-ecu-pct", e["thrust_table_throttle_pct"],
                           e["thrust_table_rpm_pct"], "            ")
        spool = _spool_xml(p, ad, bd, cd)
        thrust_tab = _table1d(f"{p}/rpm-pct", e["thrust_table_rpm_pct"], e["thrust_table_lbf"],
                              "              ")
        parts.append(f"""    <channel name="{side} engine" execrate="1">
      <fcs_function name="{p}/throttle-pct">
        <function>
          <product><value>100</value><property>fcs/throttle-cmd-norm[{i}]</property></product>
        </function>
        <clipto><min>0</min><max>100</max></clipto>
      </fcs_function>
    </channel>
    <channel name="{side} engine ECU" execrate="{ecu_frames}">
      <pure_gain name="{p}/throttle-ecu-pct">
        <input>{p}/throttle-pct</input>
        <gain>1</gain>
      </pure_gain>
    </channel>
    <channel name="{side} engine spool">
      <fcs_function name="{p}/rpm-cmd-pct">
        <function>
{rpm_tab}
        </function>
      </fcs_function>
{spool}
      <fcs_function name="{p}/thrust-lbf">
        <function>
          <difference>
{thrust_tab}
            <product>
              <value>{_num(e["ram_drag_coef"])}</value>
              <property>aero/qbar-psf</property>
              <property>metrics/Sw-sqft</property>
            </product>
          </difference>
        </function>
      </fcs_function>
    </channel>""")
    return "\n".join(parts)


SPOOL_A = ((-1.336, -0.7314), (1.0, 0.0))  # NASA JetCat P70 spool model, RPM % dynamics
SPOOL_B = (1.0, 0.0)
SPOOL_C = (-0.1474, 0.7314)


def spool_discrete(dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold discretization of NASA's spool model at the frame step dt [s]."""
    from scipy.linalg import expm

    a, b = np.array(SPOOL_A), np.array(SPOOL_B).reshape(2, 1)
    m = expm(np.block([[a, b], [np.zeros((1, 3))]]) * dt)
    return m[:2, :2], m[:2, 2], np.array(SPOOL_C)


def _spool_xml(p: str, ad: np.ndarray, bd: np.ndarray, cd: np.ndarray) -> str:
    """Discrete state space in properties, so the harness can start it at steady state.

    x1, x2 = {p}/spool-x1, -x2; next state computed from the old one, then copied.
    """
    def lin(coefs: Sequence[tuple[float, str]]) -> str:
        terms = "".join(f"<product><value>{_num(c)}</value><property>{v}</property></product>"
                        for c, v in coefs if c != 0.0)
        return f"<sum>{terms}</sum>"

    u, x1, x2 = f"{p}/rpm-cmd-pct", f"{p}/spool-x1", f"{p}/spool-x2"
    rows = [
        (f"{p}/spool-x1-next", lin([(ad[0, 0], x1), (ad[0, 1], x2), (bd[0], u)])),
        (f"{p}/spool-x2-next", lin([(ad[1, 0], x1), (ad[1, 1], x2), (bd[1], u)])),
        (f"{p}/rpm-pct", lin([(cd[0], x1), (cd[1], x2)])),
    ]
    out = [f"""      <fcs_function name="{name}">
        <function>{expr}</function>
      </fcs_function>""" for name, expr in rows]
    for x in (x1, x2):
        out.append(f"""      <pure_gain name="{x}-update">
        <input>{x}-next</input>
        <gain>1</gain>
        <output>{x}</output>
      </pure_gain>""")
    return "\n".join(out)


def _engine_forces(params: dict) -> str:
    e = params["engines"]
    out = []
    for side, pos, ang in (("left", e["left_pos_in"], e["left_angles_deg"]),
                           ("right", e["right_pos_in"], e["right_angles_deg"])):
        theta, psi = math.radians(ang[1]), math.radians(ang[2])
        d = (math.cos(theta) * math.cos(psi), math.cos(theta) * math.sin(psi), -math.sin(theta))
        x, y, z = _ars_to_structural_in(pos)
        out.append(f"""    <force name="{side}-engine" frame="BODY">
      <function><property>propulsion/{side}/thrust-lbf</property></function>
      {_location(None, (x, y, z))}
      <direction><x>{_num(d[0])}</x><y>{_num(d[1])}</y><z>{_num(d[2])}</z></direction>
    </force>""")
    return "  <external_reactions>\n" + "\n".join(out) + "\n  </external_reactions>"


def _gear_xml(params: dict) -> str:
    g = params["gear"]
    out = []
    for name, key, k, spring, damp in (("NOSE", "nose_pos_in", 0, None, None),
                                       ("LEFT_MAIN", "left_main_pos_in", 1, None, None),
                                       ("RIGHT_MAIN", "right_main_pos_in", 2, None, None)):
        del spring, damp
        x, y, z = _ars_to_structural_in(g[key])
        out.append(f"""    <contact type="BOGEY" name="{name}">
      {_location(None, (x, y, z))}
      <static_friction>0.8</static_friction>
      <dynamic_friction>0.5</dynamic_friction>
      <rolling_friction>0.02</rolling_friction>
      <spring_coeff unit="LBS/FT">{_num(g["spring_lbf_per_ft"][k])}</spring_coeff>
      <damping_coeff unit="LBS/FT/SEC">{_num(g["damping_lbf_s_per_ft"][k])}</damping_coeff>
      <max_steer unit="DEG">{"10" if k == 0 else "0"}</max_steer>
      <brake_group>{"NONE" if k == 0 else ("LEFT" if k == 1 else "RIGHT")}</brake_group>
      <retractable>1</retractable>
    </contact>""")
    return "  <ground_reactions>\n" + "\n".join(out) + "\n  </ground_reactions>"


# --------------------------------------------------------------------------- top level

HEADER_DOC = """  <!--
  FAULT INJECTION PROPERTIES (read every step; set them from the harness at any time):
    fault/damage-case                 0 = none, 1..6 = NASA's dC6_damage cases in order:
                                      {cases}.
                                      Selects static increments, rate scale factors and
                                      increments, lost surfaces and the mass/cg/inertia change.
    fault/dCm_alpha        [1/rad]    dCm = dCm_alpha * (alpha - fault/alpha_ref-rad)
    fault/alpha_ref-rad    [rad]      reference alpha of that increment (set it to the trim alpha)
    fault/dCl_p            [-]        dCl = dCl_p * p b/(2V)
    fault/<segment>/effectiveness     0..1, multiplies the aero effect of that segment
    fault/<segment>/stuck             1 = the surface stays at fault/<segment>/stuck-rad [rad]
  SURFACE COMMANDS: fcs/<segment>-cmd-rad (radians), segments:
    {segs}.
  Each goes through a {delay_ms:g} ms delay and a {bw:g} Hz first-order actuator with a
  {rl:g} deg/s rate limit and NASA's position limits; fcs/<segment>-pos-rad is the position.
  Sign conventions: elevator, ailerons, flaps + trailing edge down; rudder + trailing edge left;
  spoilers + up.
  THROTTLE: fcs/throttle-cmd-norm[0] (left), [1] (right), 0..1 = 0..100 % handle.
  -->"""


def generate(data_dir: Path, dt: float = 1.0 / 200.0) -> dict[str, str]:
    """Return {relative path: file text} of the generated aircraft directory ``gtm_t2``."""
    src = SourceData.load(data_dir)
    p = src.params
    segs = segments(p)
    mg = mass_geometry(p)
    pms = damage_point_masses(p, mg)
    ixz_file = mg.ixz  # with negated_crossproduct_inertia="false" (see the data README)
    ixy_file = -mg.ixy
    pm_xml = []
    for case_pms in pms:
        for pm in case_pms:
            x, y, z = pm.location_in
            pm_xml.append(f"""    <pointmass name="{pm.name}">
      <weight unit="LBS">0</weight>
      {_location(None, (x, y, z))}
    </pointmass>""")
    cg, rp = mg.cg_in, mg.aero_rp_in
    doc = HEADER_DOC.format(
        cases=", ".join(f"{k} = {c['name']}" for k, c in enumerate(p["damage"], start=1)),
        segs=", ".join(s.name for s in segs),
        delay_ms=1000 * p["actuators"]["command_delay_s"], bw=p["actuators"]["bandwidth_hz"],
        rl=p["actuators"]["rate_limit_deg_s"])
    xml = f"""<?xml version="1.0"?>
<!-- GENERATED by harness/aircraft/modelgen.py from NASA's T2 data: do not edit by hand. -->
<fdm_config name="NASA AirSTAR T2 (5.5 % GTM)" version="2.0" release="BETA">
  <fileheader>
    <author>airstar-harness generator</author>
    <description>NASA AirSTAR T2, 5.5 % dynamically scaled Generic Transport Model</description>
    <license>NASA Open Source Agreement 1.3 (source data)</license>
    <reference refID="LAR-17625-1" author="NASA Langley Research Center"
               title="GTM_DesignSim v1308: {src.version}" date="2013"/>
    <note>{ATTRIBUTION}</note>
    <note>Generated for a fixed step of {_num(dt)} s (command delay and ECU rate in frames).</note>
  </fileheader>
{doc}
  <metrics>
    <wingarea unit="FT2">{_num(mg.S_ft2)}</wingarea>
    <wingspan unit="FT">{_num(mg.b_ft)}</wingspan>
    <chord unit="FT">{_num(mg.cbar_ft)}</chord>
    {_location("AERORP", rp)}
    {_location("EYEPOINT", (cg[0], 0.0, cg[2]))}
    {_location("VRP", cg)}
  </metrics>
  <mass_balance negated_crossproduct_inertia="false">
    <ixx unit="SLUG*FT2">{_num(mg.ixx)}</ixx>
    <iyy unit="SLUG*FT2">{_num(mg.iyy)}</iyy>
    <izz unit="SLUG*FT2">{_num(mg.izz)}</izz>
    <ixy unit="SLUG*FT2">{_num(ixy_file)}</ixy>
    <ixz unit="SLUG*FT2">{_num(ixz_file)}</ixz>
    <iyz unit="SLUG*FT2">{_num(mg.iyz)}</iyz>
    <emptywt unit="LBS">{_num(mg.weight_lb)}</emptywt>
    {_location("CG", cg)}
{chr(10).join(pm_xml)}
  </mass_balance>
{_gear_xml(p)}
  <propulsion/>
{_engine_forces(p)}
  <system name="faults">
{_declared_properties(segs)}
  </system>
  <flight_control name="T2 surfaces">
{_fcs_xml(p, segs, dt)}
{_damage_mass_channel(pms, 0)}
  </flight_control>
  <system name="engines">
    <property value="0">fcs/throttle-cmd-norm[0]</property>
    <property value="0">fcs/throttle-cmd-norm[1]</property>
    <property value="0">propulsion/left/spool-x1</property>
    <property value="0">propulsion/left/spool-x2</property>
    <property value="0">propulsion/right/spool-x1</property>
    <property value="0">propulsion/right/spool-x2</property>
{_engine_xml(p, dt)}
  </system>
{_aero_xml(src, segs)}
</fdm_config>
"""
    params_json = _runtime_params(p, segs, mg, src.version, dt, aero_envelope(src.aero, p))
    return {"gtm_t2.xml": xml, "t2_params.json": params_json}


def aero_envelope(aero: dict[str, np.ndarray], params: dict) -> dict[str, float]:
    """Trimmable alpha range of the clean airframe [deg]: table start to stall.

    Stall is where the clean lift coefficient (beta = 0) reaches the CL of NASA's flaps-0
    stall speed at its reference weight (sea-level density, speeds as EAS).
    """
    alpha = aero["C6_bas/alpha"]
    j = list(aero["C6_bas/beta"]).index(0.0)
    cx, cz = aero["C6_bas/data"][:, j, 0], aero["C6_bas/data"][:, j, 2]
    a = np.radians(alpha)
    cl = cx * np.sin(a) - cz * np.cos(a)
    env = params["flight_envelope"]
    v = env["stall_speed_kt"]["flaps0"] * 1.6878099  # ft/s
    cl_stall = env["stall_ref_weight_lb"] / (0.5 * 0.0023769 * v**2 * params["geometry"]["S_ft2"])
    k = int(np.argmax(cl >= cl_stall))  # first table point at or above
    alpha_stall = float(np.interp(cl_stall, cl[k - 1:k + 1], alpha[k - 1:k + 1]))
    return {"alpha_min_deg": float(alpha[0]), "alpha_stall_deg": round(alpha_stall, 3),
            "cl_stall": round(float(cl_stall), 4)}


# AirSTAR's inherent loop latencies besides the actuator's command delay, and where NASA's T2
# simulation puts them (GTM_DesignSim v1308, gtm_design/gtm_design.slx). The sensor values come
# from t2_params.toml [sensors]; the uplink delay is only in the Simulink model, transcribed
# here with its block path.
UPLINK_DELAY_S = 0.005
LOOP_LATENCY_SOURCE = (
    "NASA GTM_DesignSim v1308 gtm_design/gtm_design.slx: TransportDelay/AntiAliasing "
    "(first order, tau = 1/2/pi/16 s, on AirData, MAG3 rates and accelerations, surface pots), "
    "TransportDelay/Transport Delay on Bus (15e-3 s on AirData, MIDG, MAG3, SurfacePos), "
    "Sensors/MIDG II 50 Hz (zero-order hold at 50 Hz, then 40e-3 s on phi theta psi), "
    "TransportDelay/Transport Delay on Bus1 (uplink: 5e-3 s on the surface and throttle "
    "commands); actuators (10e-3 s, 5 Hz) are in 'actuators'")


def loop_latencies(sensors: dict) -> dict:
    """The inherent loop latencies the harness applies (harness.aircraft.sensor_path, the uplink)."""
    return {"source": LOOP_LATENCY_SOURCE,
            "anti_aliasing_hz": sensors["air_data_filter_hz"],
            "sensor_bus_delay_s": sensors["bus_delay_s"],
            "ins_rate_hz": sensors["inertial_unit_rate_hz"],
            "ins_extra_delay_s": sensors["inertial_unit_extra_delay_s"],
            "uplink_delay_s": UPLINK_DELAY_S}


def aero_wiring() -> dict:
    """NASA's wiring of the T2 aero model the generator follows, each number with its block."""
    return {"source": f"NASA {SLX}; values: fractions or flags per coefficient [CX CY CZ "
                      "Cl Cm Cn], or a spanwise arm y/b",
            **{k: {"value": list(w.value), "block": w.block, "meaning": w.meaning}
               for k, w in AERO_WIRING.items()}}


def _runtime_params(p: dict, segs: Sequence[Segment], mg: MassGeometry, version: str,
                    dt: float, envelope: dict[str, float]) -> str:
    """The parameters the harness needs at run time, with their provenance."""
    data = {
        "provenance": ATTRIBUTION + " Transcribed to JSON by harness/aircraft/modelgen.py from "
                      "t2_params.toml; units as named.",
        "aero_database": version,
        "frame_dt_s": dt,
        "aero_envelope": envelope,
        "geometry": {"S_ft2": mg.S_ft2, "b_ft": mg.b_ft, "cbar_ft": mg.cbar_ft,
                     "cg_in": mg.cg_in, "aero_rp_in": mg.aero_rp_in},
        "mass": {"weight_lb": mg.weight_lb, "Ixx": mg.ixx, "Iyy": mg.iyy, "Izz": mg.izz,
                 "Ixz": mg.ixz, "Ixy": mg.ixy, "Iyz": mg.iyz},
        "segments": [{"name": s.name, "group": s.group, "label": s.label,
                      "min_deg": s.min_deg, "max_deg": s.max_deg} for s in segs],
        "actuators": {k: p["actuators"][k] for k in
                      ("bandwidth_hz", "rate_limit_deg_s", "command_delay_s")},
        "sensors": p["sensors"],
        "loop_latencies": loop_latencies(p["sensors"]),
        "aero_wiring": aero_wiring(),
        "engines": p["engines"],
        "gear": p["gear"],
        "flight_envelope": p["flight_envelope"],
        "damage_cases": [c["name"] for c in p["damage"]],
        "damage": p["damage"],
    }
    return jsonio.dumps(data, indent=2, sort_keys=True) + "\n"


def write(out_dir: Path, files: dict[str, str]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    for rel, text in files.items():
        (out_dir / rel).write_text(text)
