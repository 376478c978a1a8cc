"""The template schema: every section of a design template and every key in it, in one place.

A template is a TOML file, one design per file. Lengths are mm; angles are given in degrees in
the template (keys ending in ``_deg``) and converted to radians when the design is made: inside
gearcad everything is radians. Each :class:`Key` carries its type, whether it is required, its
default and a domain check. Defaults of ``None`` are derived by the module that uses the key
(the part dimensions by :mod:`gearcad.solids.dims`, the check settings by
:mod:`gearcad.checks.settings`, the contact inputs by :mod:`gearcad.engineering.contact`);
``d1 = m z1`` is the FS pitch diameter, ``d2 = m z2`` the CS pitch diameter.

This module imports nothing from gearcad: every layer reads its keys here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

@dataclass(frozen=True)
class Key:
    """One template key: its type, whether it is required, its default and a domain check.

    ``check`` returns None when the value is fine, or a short text naming the limit broken.
    """

    kind: type
    required: bool = True
    default: Any = None
    check: Callable[[Any], str | None] | None = None
    doc: str = ""


def positive(v):
    return None if v > 0 else "must be > 0"


def non_negative(v):
    return None if v >= 0 else "must be >= 0"


def at_least(lo):
    return lambda v: None if v >= lo else f"must be >= {lo}"


def between(lo, hi):
    return lambda v: None if lo <= v <= hi else f"must lie in [{lo}, {hi}]"


def in_open(lo, hi):
    return lambda v: None if lo < v < hi else f"must lie in ({lo}, {hi})"


def one_of(*choices):
    return lambda v: None if v in choices else "must be one of " + ", ".join(map(repr, choices))


DESIGN_SECTIONS: dict[str, dict[str, Key]] = {
    "": {"name": Key(str, doc="design name; output folder out/<name>/")},
    "gear": {
        "module": Key(float, check=positive, doc="module m, mm"),
        "z_flexspline": Key(int, check=between(20, 10000), doc="FS tooth count z1"),
        "z_circular_spline": Key(int, check=between(21, 10100), doc="CS tooth count z2 > z1"),
    },
    "wave_generator": {
        "model": Key(str, check=one_of("cosine", "ellipse"), doc="deformation model"),
        "lobes": Key(int, required=False, default=2, check=at_least(2), doc="WG lobes n"),
        "kappa": Key(float, required=False, default=1.0, check=positive,
                     doc="radial deformation coefficient"),
        "w0": Key(float, required=False, default=None, check=positive,
                  doc="maximum radial deformation, mm (default kappa*m*(z2-z1)/2)"),
        "preserve_neutral_length": Key(bool, required=False, default=False,
                                       doc="adjust the base radius so the deformed neutral "
                                           "curve keeps the length 2 pi r_m"),
    },
    "tooth": {
        "ha": Key(float, check=positive, doc="addendum, mm"),
        "h": Key(float, check=positive, doc="whole depth, mm"),
        "ds": Key(float, check=positive,
                  doc="distance from the neutral line to the root line, mm"),
        "rho_a": Key(float, check=positive, doc="convex arc radius, mm"),
        "rho_f": Key(float, check=positive, doc="concave arc radius, mm"),
        "la": Key(float, doc="convex centre offset along x1, mm"),
        "Xa": Key(float, doc="convex centre offset below the pitch line, mm"),
        "lf": Key(float, doc="concave centre offset beyond half a pitch, mm"),
        "Xf": Key(float, doc="concave centre offset above the pitch line, mm"),
        "delta_L_deg": Key(float, check=in_open(0.0, 90.0), doc="tangent inclination, degrees"),
        "hl": Key(float, check=non_negative, doc="length of the common tangent BC, mm"),
        "g1_tolerance": Key(float, required=False, default=2.5e-4, check=positive,
                            doc="largest allowed miss of the common tangent, mm"),
        "derive_offsets": Key(bool, required=False, default=False,
                              doc="derive lf and Xf so that the profile is exactly G1"),
    },
    "circular_spline": {
        "root_clearance": Key(float, required=False, default=None, check=positive,
                              doc="radial clearance of the CS root circle beyond the FS tip "
                                  "path, mm (default 0.15 m)"),
        "tip_radius": Key(float, required=False, default=None, check=positive,
                          doc="CS tip circle radius, mm (default: lowest contact point of the "
                              "CS convex flank)"),
        "max_arc_gap": Key(float, required=False, default=1e-2, check=positive,
                           doc="largest miss between the fitted concave and convex arcs that "
                               "is bridged by their common tangent, mm"),
    },
}



# part dimensions (the solid layer)
_P = dict(required=False, default=None, check=positive)

#: the flexspline's axial dimensions when the template leaves them out, as fractions of the
#: pitch diameter d1 (the solids, the coning model and the checks all take them from here,
#: through :func:`gearcad.core.design.flexspline_axial`)
FS_FACE_WIDTH_PER_D1 = 0.1
FS_LENGTH_PER_D1 = 0.6


def flexspline_axial(design) -> tuple[float, float]:
    """``(face width b, length L)`` of the flexspline, mm: the template's
    ``flexspline.face_width`` and ``flexspline.length``, else the defaults
    ``FS_FACE_WIDTH_PER_D1`` and ``FS_LENGTH_PER_D1`` of ``d1``."""
    fs = (design.parts or {}).get("flexspline", {}) or {}
    d1 = 2 * design.r_p1
    b = fs.get("face_width")
    L = fs.get("length")
    return (FS_FACE_WIDTH_PER_D1 * d1 if b is None else float(b),
            FS_LENGTH_PER_D1 * d1 if L is None else float(L))

PART_SECTIONS: dict[str, dict[str, Key]] = {
    "flexspline": {
        "type": Key(str, required=False, default="cup", check=one_of("cup", "hat"),
                    doc="'cup' (diaphragm and hub inside the wall) or 'hat' (diaphragm turned "
                        "outward into a flange)"),
        "face_width": Key(float, **_P,
                          doc=f"face width b of the toothed rim, mm (default {FS_FACE_WIDTH_PER_D1:g} "
                              "* pitch diameter)"),
        "wall_thickness": Key(float, **_P,
                              doc="thin cylindrical wall, mm (default 0.6 * rim thickness; must be "
                                  "below the rim thickness, root radius - bore radius)"),
        "length": Key(float, **_P,
                      doc="axial length from the open end to the outer face of the diaphragm, mm "
                          f"(default {FS_LENGTH_PER_D1:g} d1)"),
        "fillet_radius": Key(float, **_P,
                             doc="fillet from the wall into the diaphragm (the fatigue-critical "
                                 "inner fillet), mm (default 0.06 d1)"),
        "diaphragm_thickness": Key(float, **_P, doc="mm (default: wall_thickness)"),
        "hub_diameter": Key(float, **_P,
                            doc="cup: outer diameter of the hub (boss), default 0.4 d1; "
                                "hat: outer diameter of the flange, default 1.4 d1"),
        "hub_bore_diameter": Key(float, **_P,
                                 doc="cup: bore of the hub, default 0.16 d1; hat: inner "
                                     "diameter of the flange, default 1.2 d1"),
        "hub_thickness": Key(float, **_P, doc="axial thickness of hub/flange, mm "
                                              "(default 0.08 d1)"),
        "bolt_count": Key(int, required=False, default=8, check=between(0, 360),
                          doc="bolt holes in the hub/flange (0: none)"),
        "bolt_circle_diameter": Key(float, **_P,
                                    doc="mm (default: middle of the hub ring)"),
        "bolt_hole_diameter": Key(float, **_P,
                                  doc="mm (default 0.35 * radial width of the hub ring)"),
    },
    "circular_spline": {
        "face_width": Key(float, **_P, doc="axial width of the ring, mm (default: FS face width)"),
        "outer_diameter": Key(float, **_P, doc="mm (default 1.3 d2)"),
        "bolt_count": Key(int, required=False, default=12, check=between(0, 360),
                          doc="axial bolt holes through the ring (0: none)"),
        "bolt_circle_diameter": Key(float, **_P,
                                    doc="mm (default: middle between root circle and outer "
                                        "diameter)"),
        "bolt_hole_diameter": Key(float, **_P,
                                  doc="mm (default 0.35 * (outer radius - root radius))"),
        "exact_spline": Key(bool, required=False, default=False,
                            doc="true: each CS flank one B-spline fitted to the exact conjugate "
                                "points (a few nm from them) instead of the fitted arcs"),
    },
    "wave_generator": {
        "width": Key(float, **_P, doc="axial width of cam and bearing, mm (default: FS face "
                                      "width)"),
        "bearing_section": Key(float, **_P,
                               doc="radial section of the flexible bearing, mm (default 0.06 d1)"),
        "bore_diameter": Key(float, **_P, doc="cam bore, mm (default 0.3 d1)"),
        "bearing_ring": Key(bool, required=False, default=True,
                            doc="model the flexible bearing as a simple ring around the cam"),
    },
}


# meshing-check settings (the CLI flags override them)
CHECK_DEFAULTS = {"angles": 181, "angles_3d": 37, "tessellation": 4e-5, "contact_tol": 1e-3,
                  "backlash_teeth": 10, "coning": True, "cup_length": None,
                  "allowed_penetration": None, "sections": 3, "parts_check": True}

CHECK_SECTION: dict[str, Key] = {
    "angles": Key(int, required=False, default=None, check=between(3, 100000),
                  doc="WG angles over one lobe period in the 2D sweep (default 181)"),
    "angles_3d": Key(int, required=False, default=None, check=between(1, 10000),
                     doc="WG angles of the mesh check of the built parts (default 37)"),
    "tessellation": Key(float, required=False, default=None,
                        check=lambda v: None if 0 < v <= 1e-3 else "must lie in (0, 0.001] mm",
                        doc="chord deflection of the built parts' meshes where the teeth "
                            "meet, mm (default 4e-5; the check's band follows from it)"),
    "sections": Key(int, required=False, default=None, check=between(1, 101),
                    doc="axial sections of the mesh check, front to rear over the face width "
                        "(default 3: front, middle, rear)"),
    "parts_check": Key(bool, required=False, default=None,
                       doc="run the mesh check of the built parts (default true; --no-3d "
                           "skips it)"),
    "contact_tol": Key(float, required=False, default=None, check=positive,
                       doc="a tooth counts as in contact at clearance <= this, mm "
                           "(default 1e-3)"),
    "backlash_teeth": Key(int, required=False, default=None, check=at_least(1),
                          doc="teeth from the major axis in the backlash table (10)"),
    "coning": Key(bool, required=False, default=None,
                  doc="judge the whole face width under the coning model: the 2D coning "
                      "sections and the mesh check's sections enter the verdict (default "
                      "true; false: the nominal section only, and the verdict says so)"),
    "coning_front": Key(float, required=False, default=None, check=positive,
                        doc="w0 factor at the front (open end) section"),
    "coning_middle": Key(float, required=False, default=None, check=positive,
                         doc="w0 factor at the middle section"),
    "coning_rear": Key(float, required=False, default=None, check=positive,
                       doc="w0 factor at the rear (diaphragm side) section"),
    "cup_length": Key(float, required=False, default=None, check=positive,
                      doc="diaphragm to the open end of the cup, mm (coning model)"),
    "allowed_penetration": Key(float, required=False, default=None,
                               check=between(-100.0, 100.0),
                               doc="penetration the verdict allows, um (default: the CS flank "
                                   "as built, arcs and bridge, from the exact conjugate points, "
                                   "plus 1 nm; negative: a clearance demanded)"),
}


# contact quantities (Hertz line contact, EHL film)
CONTACT_SECTION: dict[str, Key] = {
    "tooth_load_N": Key(float, required=False, default=20.0, check=positive,
                        doc="normal load on one tooth pair, N"),
    "face_width": Key(float, required=False, default=None, check=positive,
                      doc="loaded face width, mm (default the FS face width, else 0.2 r_p1)"),
    "E_flexspline_MPa": Key(float, required=False, default=206000.0, check=positive,
                            doc="Young's modulus of the FS, MPa"),
    "nu_flexspline": Key(float, required=False, default=0.3, check=lambda v: None if 0 <= v < 0.5
                         else "must lie in [0, 0.5)", doc="Poisson's ratio of the FS"),
    "E_circular_spline_MPa": Key(float, required=False, default=206000.0, check=positive,
                                 doc="Young's modulus of the CS, MPa"),
    "nu_circular_spline": Key(float, required=False, default=0.3,
                              check=lambda v: None if 0 <= v < 0.5 else "must lie in [0, 0.5)",
                              doc="Poisson's ratio of the CS"),
    "viscosity_Pa_s": Key(float, required=False, default=0.1, check=positive,
                          doc="lubricant dynamic viscosity at the inlet, Pa s"),
    "pressure_viscosity_per_GPa": Key(float, required=False, default=20.0, check=positive,
                                      doc="pressure-viscosity coefficient alpha, 1/GPa"),
    "wg_speed_rpm": Key(float, required=False, default=2000.0, check=positive,
                        doc="wave-generator speed relative to the CS, rpm"),
    "Ra_flexspline_um": Key(float, required=False, default=0.2, check=positive,
                            doc="FS flank roughness Ra, um"),
    "Ra_circular_spline_um": Key(float, required=False, default=0.4, check=positive,
                                 doc="CS flank roughness Ra, um"),
}



# tolerances for the sensitivity study
DEFAULT_TOLERANCES = {  # mm, rad. lf and Xf follow from the others (the tooth stays G1)
    "ha": 2e-3, "h": 2e-3, "ds": 2e-3, "rho_a": 2e-3, "rho_f": 2e-3, "la": 2e-3, "Xa": 2e-3,
    "hl": 2e-3, "delta_L": math.radians(0.02), "w0": 2e-3,
}


TOLERANCE_SECTION: dict[str, Key] = {  # template [tolerances]: +- tolerance per parameter (mm; delta_L_deg in degrees)
    **{k: Key(float, required=False, default=v, check=positive, doc=f"tolerance of {k}, mm")
       for k, v in DEFAULT_TOLERANCES.items() if k != "delta_L"},
    "delta_L_deg": Key(float, required=False, default=0.02, check=positive,
                       doc="tolerance of delta_L, degrees"),
}



# loaded behaviour (gearcad load): load sharing, torsional stiffness, efficiency, FS stress
#: the rated torque when the template gives none: the catalogue rating of a size-20 cup-type
#: unit (34 N m at d1 = 50.8 mm, ratio 80), scaled with the cube of the pitch diameter
RATED_TORQUE_SIZE20_NM = 34.0
RATED_TORQUE_D1_MM = 50.8
#: momentary (shock) limit over the rated torque, as the size-20 catalogue rates it (191 / 34)
MOMENTARY_PER_RATED = 5.6
#: catalogue breakpoints of the three-slope twist curve as fractions of the rated torque
#: (size 20: T1 = 7, T2 = 25 N m at 34 N m rated)
T1_PER_RATED = 0.2
T2_PER_RATED = 0.73

_OPT_POS = dict(required=False, default=None, check=positive)

LOAD_SECTION: dict[str, Key] = {
    "rated_torque_Nm": Key(float, **_OPT_POS,
                           doc=f"rated output torque, N m (default {RATED_TORQUE_SIZE20_NM:g} "
                               f"(d1 / {RATED_TORQUE_D1_MM:g} mm)^3)"),
    "momentary_torque_Nm": Key(float, **_OPT_POS,
                               doc=f"momentary limit, N m: a larger load is an error "
                                   f"(default {MOMENTARY_PER_RATED:g} x rated)"),
    "T1_Nm": Key(float, **_OPT_POS, doc=f"first breakpoint of the three-slope twist fit, N m "
                                        f"(default {T1_PER_RATED:g} x rated)"),
    "T2_Nm": Key(float, **_OPT_POS, doc=f"second breakpoint, N m (default {T2_PER_RATED:g} x "
                                        f"rated)"),
    "wg_angles": Key(int, required=False, default=24, check=between(1, 10000),
                     doc="WG angles over one lobe period of the load-sharing solve"),
    "friction_model": Key(str, required=False, default="film", check=one_of("film", "constant"),
                          doc="'film': the flank friction coefficient from the film ratio "
                              "(boundary below 1, full film above 3, linear between); "
                              "'constant': friction"),
    "friction": Key(float, required=False, default=0.06, check=non_negative,
                    doc="flank friction coefficient of the 'constant' model"),
    "friction_boundary": Key(float, required=False, default=0.1, check=non_negative,
                             doc="flank friction coefficient at film ratio <= 1"),
    "friction_full_film": Key(float, required=False, default=0.03, check=non_negative,
                              doc="flank friction coefficient at film ratio >= 3"),
    "bearing_ball_diameter": Key(float, **_OPT_POS,
                                 doc="WG bearing ball diameter, mm (default 0.5 x "
                                     "bearing_section)"),
    "bearing_ball_count": Key(int, required=False, default=None, check=at_least(3),
                              doc="WG bearing balls (default: pitch circumference / 1.25 ball "
                                  "diameters)"),
    "bearing_f0": Key(float, required=False, default=2.0, check=non_negative,
                      doc="Palmgren lubrication factor f0 of the WG bearing (viscous term)"),
    "bearing_f1": Key(float, required=False, default=0.001, check=non_negative,
                      doc="Palmgren load factor f1 of the WG bearing"),
    "bearing_viscosity_cSt": Key(float, **_OPT_POS,
                                 doc="kinematic viscosity in the WG bearing, cSt (default "
                                     "[contact] viscosity_Pa_s / 900 kg/m^3)"),
    "no_load_torque_Nmm": Key(float, required=False, default=0.0, check=non_negative,
                              doc="extra input torque lost at no load, N mm (seals, churning)"),
    "cs_tooth_compliance": Key(float, required=False, default=1.0, check=non_negative,
                               doc="CS tooth bending and shear compliance over the FS tooth's "
                                   "at the same contact point"),
    "root_stress_concentration": Key(float, required=False, default=1.6, check=at_least(1.0),
                                     doc="stress-concentration factor Kt at the FS tooth root "
                                         "(tooth load)"),
    "rim_stress_concentration": Key(float, required=False, default=1.0, check=at_least(1.0),
                                    doc="stress-concentration factor on the rim bending stress "
                                        "under the tooth roots"),
    "safety_factor_target": Key(float, required=False, default=2.5, check=positive,
                                doc="Goodman safety factor a design is warned below"),
}

# the flexspline's strength (its elastic constants are [contact]'s E_flexspline_MPa, nu_flexspline)
MATERIAL_SECTION: dict[str, Key] = {
    "name": Key(str, required=False, default="steel",
                doc="material name, for the reports (default: a Ni-Cr-Mo flexspline steel, "
                    "SNCM439 / AISI 4340 quenched and tempered to 1200 MPa)"),
    "ultimate_MPa": Key(float, required=False, default=1200.0, check=positive,
                        doc="ultimate tensile strength, MPa"),
    "yield_MPa": Key(float, required=False, default=1050.0, check=positive,
                     doc="yield strength, MPa"),
    "endurance_limit_MPa": Key(float, required=False, default=540.0, check=positive,
                               doc="fully reversed endurance limit of the part as made, MPa "
                                   "(default 0.5 ultimate x 0.9 for the machined surface)"),
}



# tooth modifications of the flexspline (gearcad.core.modification); micrometres
MODIFICATION_SECTION: dict[str, Key] = {
    "backlash_allowance": Key(float, required=False, default=0.0, check=between(0.0, 100.0),
                              doc="um: the FS tooth thinned by a normal offset of both flanks "
                                  "(the CS space stays as designed), every section"),
    "tip_relief": Key(float, required=False, default=0.0, check=between(0.0, 100.0),
                      doc="um: depth of the FS tip-corner relief, normal to the flank at the "
                          "tip line (a straight chamfer; below half the tip width)"),
    "tip_relief_length": Key(float, required=False, default=0.0, check=between(0.0, 1000.0),
                             doc="um: length of the relief along the flank from the tip "
                                 "corner (shorter than the tip arc, the convex arc AB)"),
    "axial": Key(str, required=False, default="none",
                 check=one_of("none", "auto", "linear", "crowned"),
                 doc="law along the face width: 'none'; 'auto' (computed per section by the "
                     "2D engine); 'linear' or 'crowned' from the four gradients below"),
    "shift_front": Key(float, required=False, default=0.0, check=between(-100.0, 100.0),
                       doc="um per mm from the nominal section towards the front (open) end: "
                           "radial shift of the tooth form, negative towards the axis"),
    "shift_rear": Key(float, required=False, default=0.0, check=between(-100.0, 100.0),
                      doc="um per mm towards the rear (diaphragm) end: radial shift"),
    "thinning_front": Key(float, required=False, default=0.0, check=between(-100.0, 100.0),
                          doc="um per mm towards the front: normal offset of both flanks, "
                              "positive thinner"),
    "thinning_rear": Key(float, required=False, default=0.0, check=between(-100.0, 100.0),
                         doc="um per mm towards the rear: normal offset, positive thinner"),
}


def _merge(*tables: dict[str, dict[str, Key]]) -> dict[str, dict[str, Key]]:
    out: dict[str, dict[str, Key]] = {}
    for table in tables:
        for sec, keys in table.items():
            out.setdefault(sec, {}).update(keys)
    return out


#: every section of a design template ("" is the top level) and its keys
SECTIONS: dict[str, dict[str, Key]] = _merge(
    DESIGN_SECTIONS, PART_SECTIONS,
    {"check": CHECK_SECTION, "contact": CONTACT_SECTION, "tolerances": TOLERANCE_SECTION,
     "load": LOAD_SECTION, "material": MATERIAL_SECTION, "modification": MODIFICATION_SECTION})
