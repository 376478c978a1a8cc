"""The three parts as build123d objects (the line / sketch / part triad of bd_warehouse).

- :class:`FlexsplineToothLine`, :class:`FlexsplinePlan`, :class:`FlexsplineRim`,
  :class:`Flexspline`
- :class:`CircularSplineSpaceLine`, :class:`CircularSplinePlan`, :class:`CircularSpline`
- :class:`WaveGeneratorCam`, :class:`WaveGeneratorBearing`

Each toothed plan is one closed outline assembled from the exact edges of all teeth (arcs and
lines; one pitch built once and placed by rotation), checked for endpoint and tangent
continuity (:func:`gearcad.solids.outline.check_outline`) before it becomes a wire, and
extruded once: no per-tooth booleans. Objects carry their defining numbers as attributes
(``z``, ``module``, ``pitch_radius``, ``root_radius``, ``tip_radius``, ...), so a notebook or
viewer can ``show()`` them and read them.

Placement (as manufactured, coaxial, axis = +Z): the toothed rim of the FS, the CS ring and the
WG all span z = 0 .. face width; the FS wall, diaphragm and hub continue to z = length.
"""

from __future__ import annotations

import math

import numpy as np
from build123d import BaseLineObject, BasePartObject, BaseSketchObject, Color, Face, Solid, Wire

from gearcad.core.errors import BuildError
from gearcad.solids import kernel as K
from gearcad.solids.dims import PART_NAMES
from gearcad.solids.outline import (biarc_outline, check_outline, cs_outline, cs_space_pieces, fs_kink_tol,
                      fs_outline, fs_outline_area, fs_tooth_pieces, offset_curve, signed_area)

COLORS = {"flexspline": Color(0.72, 0.74, 0.78), "circular_spline": Color(0.35, 0.38, 0.45),
          "wave_generator": Color(0.85, 0.55, 0.20), "bearing": Color(0.55, 0.70, 0.85)}


def _ccw(pieces):
    return pieces if signed_area(pieces) > 0 else K.reverse_pieces(pieces)


def _cw(pieces):
    return pieces if signed_area(pieces) < 0 else K.reverse_pieces(pieces)


# ----------------------------------------------------------------------------------------------
# flexspline


class FlexsplineToothLine(BaseLineObject):
    """One FS pitch in the gear frame: tooth 0 (D' -> tip circle -> D) as an open wire."""

    def __init__(self, analysis, mode=None):
        d = analysis.design
        pieces = fs_tooth_pieces(analysis.profile, d.r_m)
        with K.kernel_step("flexspline tooth line"):
            w = K.wire_from_edges(K.edges_from_pieces_open(pieces))
        self.pieces = pieces
        super().__init__(Wire(w))


class FlexsplinePlan(BaseSketchObject):
    """The toothed annulus of the FS rim: z1 exact double-arc teeth outside, the bore
    (radius r_m - ds) inside."""

    def __init__(self, analysis, dims, mode=None):
        d = analysis.design
        pieces = fs_outline(analysis.profile, d.r_m, d.z1)
        self.outline_check = check_outline(pieces, "flexspline outline (tooth.* keys)",
                                           fs_kink_tol(d))
        area = signed_area(pieces)
        ccw = pieces if area > 0 else K.reverse_pieces(pieces)
        with K.kernel_step("flexspline plan (tooth.*, flexspline.face_width)"):
            outer = K.outline_wire(ccw)
            bore = K.circle_wire(dims.r_bore, ccw=False)
            face = K.planar_face(outer, [bore])
        self.pieces = pieces
        self.z = d.z1
        self.module = d.module
        self.pitch_radius = d.r_p1
        self.neutral_radius = d.r_m
        self.root_radius = dims.r_root
        self.tip_radius = dims.r_tip
        self.bore_radius = dims.r_bore
        self.outline_area = abs(area) - math.pi * dims.r_bore**2
        self._ccw = ccw
        super().__init__(Face(face))

    def sector_faces(self):
        """The plan as planar faces of about ``K.TEETH_PER_SECTOR`` teeth each (radial lines
        from the bore to tooth roots); they cover exactly the plan's face."""
        n = max(2, round(self.z / K.TEETH_PER_SECTOR))
        splits = K.sector_splits(self._ccw, n, self.bore_radius)
        return K.sector_faces(self._ccw, self.bore_radius, splits, outline_outside=True)


def _extrude_plan(part, plan, width: float, what: str, step: str, check: bool, attrs,
                  sectors: bool = True) -> object:
    """Extrude a toothed plan once by ``width``; check the solid (unless ``check`` is off),
    and copy the plan's defining numbers onto the part. ``sectors``: the caps in sectors of
    about ``K.TEETH_PER_SECTOR`` teeth (the same solid, far lighter to read back, check and
    mesh); without, each cap is one face (kept for comparison)."""
    with K.kernel_step(step):
        if sectors:
            solid = K.sector_prism(plan.sector_faces(), width)
        else:
            solid = K.single_solid(K.prism(plan.wrapped, width), what)
    part.volume_brep = K.check_valid(solid, what) if check else None
    part.plan = plan
    for k in attrs:
        setattr(part, k, getattr(plan, k))
    part.face_width = width
    return solid


class FlexsplineRim(BasePartObject):
    """The toothed rim alone: the FS plan extruded once by the face width."""

    def __init__(self, analysis, dims, check: bool = True, mode=None, sectors: bool = True):
        # inside Flexspline the fused part is checked instead (check=False); benchmarks time
        # the construction alone with check=False
        from gearcad.core.modification import modification_of

        mod = analysis.modification or modification_of(analysis.design)
        if not mod.resolved:
            raise BuildError("modification.axial = 'auto': the law is computed by the checks "
                             "before the solids are built (gearcad.analyze does it)")
        if mod.any:
            solid = _modified_rim(self, analysis, dims, mod, check)
        else:
            solid = _extrude_plan(self, FlexsplinePlan(analysis, dims), dims.face_width,
                                  "flexspline rim", "flexspline rim (flexspline.face_width)",
                                  check, ("z", "module", "pitch_radius", "neutral_radius",
                                          "root_radius", "tip_radius", "bore_radius",
                                          "outline_check"), sectors)
        super().__init__(Solid(solid))
        self.label = "flexspline_rim"


def _modified_rim(part, analysis, dims, mod, check: bool):
    """The rim of a modified FS (:mod:`gearcad.solids.modified`): the section outlines at the
    front end face (z = 0), the nominal section and the rear end face, joined by ruled faces
    (one extruded section when the modification is the same along the face)."""
    from gearcad.core.modification import section_profile
    from gearcad.solids import modified as MD

    d, b = analysis.design, dims.face_width
    zs = MD.section_positions(mod, b)
    profiles = [section_profile(d, mod, float(mod.zeta(z))) for z in zs]
    outlines = [fs_outline(p, d.r_m, d.z1) for p in profiles]
    part.outline_check = check_outline(outlines[0], "flexspline outline (tooth.*, "
                                       "modification.* keys)", fs_kink_tol(d))
    for o in outlines[1:]:
        check_outline(o, "flexspline section outline (modification.* keys)", fs_kink_tol(d))
    part.rim_faces = None
    with K.kernel_step("modified flexspline rim (modification.*, flexspline.face_width)"):
        if len(zs) == 2 and profiles[0] == profiles[1]:
            ccw = MD.ccw(outlines[0], K)
            face = K.planar_face(K.outline_wire(ccw), [K.circle_wire(dims.r_bore, ccw=False)])
            solid = K.single_solid(K.prism(face, b), "flexspline rim")
        else:
            built = MD.analytic_rim([MD.ccw(o, K) for o in outlines], zs, dims.r_bore,
                                    dims.r_wall_outer)
            if built is not None:
                solid, part.rim_faces = built
            else:
                solid = MD.lofted_rim(outlines, zs, dims.r_bore, K)
    part.volume_brep = K.check_valid(solid, "flexspline rim") if check else None

    def area(z):
        return fs_outline_area(section_profile(d, mod, float(mod.zeta(z))), d.r_m, d.z1)
    part.volume_sections = MD.volume_integral(area, zs, dims.r_bore)
    part.sections = [{"z_mm": float(z), "shift_um": p.shift * 1e3, "thinning_um": p.thinning * 1e3,
                      "tip_radius": MD.tip_radius(p, d.r_m),
                      "root_radius": MD.root_radius(p, d.r_m)}
                     for z, p in zip(zs, profiles)]
    part.section_outlines = list(zip(zs, outlines))
    part.modification = mod
    part.z, part.module, part.pitch_radius = d.z1, d.module, d.r_p1
    part.neutral_radius, part.bore_radius = d.r_m, dims.r_bore
    part.root_radius = dims.r_root
    part.tip_radius = dims.r_tip
    part.face_width = b
    part.plan = None
    return solid


def _fs_body_profile(f):
    """(r, z) profile of the wall, fillets, diaphragm and hub, above the rim (z >= b)."""
    rb, ro, b, L = f.r_bore, f.r_wall_outer, f.face_width, f.length
    td, rf, Ro, th = f.diaphragm_thickness, f.fillet_radius, f.outer_fillet_radius, f.hub_thickness
    rh, rhb = f.hub_diameter / 2, f.hub_bore_diameter / 2
    c45 = math.sqrt(0.5)
    if f.type == "cup":
        return [("line", (rb, b), (ro, b)), ("line", (ro, b), (ro, L - Ro)),
                ("arc", (ro, L - Ro), (ro - Ro + Ro * c45, L - Ro + Ro * c45), (ro - Ro, L)),
                ("line", (ro - Ro, L), (rhb, L)), ("line", (rhb, L), (rhb, L - th)),
                ("line", (rhb, L - th), (rh, L - th)), ("line", (rh, L - th), (rh, L - td)),
                ("line", (rh, L - td), (rb - rf, L - td)),
                ("arc", (rb - rf, L - td), (rb - rf + rf * c45, L - td - rf + rf * c45),
                 (rb, L - td - rf)),
                ("line", (rb, L - td - rf), (rb, b))]
    return [("line", (rb, b), (ro, b)), ("line", (ro, b), (ro, L - td - rf)),
            ("arc", (ro, L - td - rf), (ro + rf - rf * c45, L - td - rf + rf * c45),
             (ro + rf, L - td)),
            ("line", (ro + rf, L - td), (rhb, L - td)), ("line", (rhb, L - td), (rhb, L - th)),
            ("line", (rhb, L - th), (rh, L - th)), ("line", (rh, L - th), (rh, L)),
            ("line", (rh, L), (rb + Ro, L)),
            ("arc", (rb + Ro, L), (rb + Ro - Ro * c45, L - Ro + Ro * c45), (rb, L - Ro)),
            ("line", (rb, L - Ro), (rb, b))]


def bolt_centers(n: int, bcd: float, phase: float = 0.0):
    a = phase + 2 * math.pi * np.arange(n) / max(n, 1)
    return [(0.5 * bcd * math.sin(t), 0.5 * bcd * math.cos(t)) for t in a]


class Flexspline(BasePartObject):
    """The flexspline as manufactured (undeformed): toothed rim (z = 0 .. b), thin wall, the
    fillet into the diaphragm, the diaphragm and the hub with its bore and bolt circle (cup
    type: all inside the wall; hat type: turned outward into a flange). The rim is extruded
    once from its plan; the rest is one revolution with the bolt holes cut by one boolean, and
    the two are glued on their shared plane z = b."""

    def __init__(self, analysis, dims, mode=None, sectors: bool = True):
        f = dims
        rim = FlexsplineRim(analysis, f, check=False, sectors=sectors)
        keys = ("flexspline.length, wall_thickness, fillet_radius, diaphragm_thickness, "
                "hub_*")
        with K.kernel_step(f"flexspline body ({keys})"):
            body = K.revolve(K.xz_profile_face(_fs_body_profile(f)))
            body = K.single_solid(body, "flexspline body")
        if f.bolt_count:
            with K.kernel_step("flexspline bolt holes (flexspline.bolt_*)"):
                tools = K.cylinders(bolt_centers(f.bolt_count, f.bolt_circle_diameter),
                                    f.bolt_hole_diameter / 2, f.length - f.hub_thickness - 1.0,
                                    f.hub_thickness + 2.0)
                body = K.single_solid(K.cut(body, tools), "flexspline body")
        faces = getattr(rim, "rim_faces", None)
        if faces is not None:     # a modified rim of exact faces: joined to the body directly
            from gearcad.solids.modified import joined_with_body

            with K.kernel_step("flexspline (rim + body, flexspline.face_width)"):
                solid = joined_with_body(faces, body, f.r_bore, f.r_wall_outer)
        else:
            with K.kernel_step("flexspline (rim + body fuse, flexspline.face_width)"):
                solid = K.single_solid(K.fuse_touching(rim.wrapped, body,
                                                       curved=getattr(rim, "modification",
                                                                      None) is not None),
                                       "flexspline")
        self.volume_brep = K.check_valid(solid, "flexspline")
        self.rim = rim
        self.dims = f
        for k in ("z", "module", "pitch_radius", "neutral_radius", "root_radius", "tip_radius",
                  "bore_radius", "face_width", "outline_check"):
            setattr(self, k, getattr(rim, k))
        self.type = f.type
        super().__init__(Solid(solid))
        self.label = "flexspline"
        self.color = COLORS["flexspline"]


# ----------------------------------------------------------------------------------------------
# circular spline


class CircularSplineSpaceLine(BaseLineObject):
    """One CS pitch in S2: tooth space 0 (left flank, root circle, right flank) and the tip
    circle to the next space, as an open wire."""

    def __init__(self, analysis, exact_spline: bool = False, mode=None):
        pieces = cs_space_pieces(analysis.cs, exact_spline)
        with K.kernel_step("circular spline space line"):
            w = K.wire_from_edges(K.edges_from_pieces_open(pieces))
        self.pieces = pieces
        super().__init__(Wire(w))


class CircularSplinePlan(BaseSketchObject):
    """The CS ring plan: outer circle, bolt holes, z2 tooth spaces inside."""

    def __init__(self, analysis, dims, mode=None):
        d, cs = analysis.design, analysis.cs
        pieces = cs_outline(cs, dims.exact_spline)
        self.outline_check = check_outline(pieces, "circular spline outline "
                                                   "(circular_spline.* keys)")
        bolts = []
        if dims.bolt_count:
            bolts = [(c, dims.bolt_hole_diameter / 2)
                     for c in bolt_centers(dims.bolt_count, dims.bolt_circle_diameter,
                                           math.pi / dims.bolt_count)]
        with K.kernel_step("circular spline plan (circular_spline.outer_diameter, bolt_*)"):
            outer = K.circle_wire(dims.outer_diameter / 2, ccw=True)
            holes = [K.outline_wire(_cw(pieces))]
            holes += [K.circle_wire(r, c, ccw=False) for c, r in bolts]
            face = K.planar_face(outer, holes)
        self._ccw = _ccw(pieces)
        self._bolts = bolts
        self.pieces = pieces
        self.z = d.z2
        self.module = d.module
        self.pitch_radius = d.r_p2
        self.root_radius = cs.root_radius
        self.tip_radius = cs.tip_radius
        self.outer_radius = dims.outer_diameter / 2
        self.exact_spline = dims.exact_spline
        super().__init__(Face(face))

    def sector_faces(self):
        """The plan as planar faces of about ``K.TEETH_PER_SECTOR`` teeth each (radial lines
        from the outer circle to tooth-space roots, clear of the bolt holes); they cover
        exactly the plan's face."""
        n = max(2, round(self.z / K.TEETH_PER_SECTOR))
        splits = K.sector_splits(self._ccw, n, self.outer_radius, self._bolts)
        return K.sector_faces(self._ccw, self.outer_radius, splits, outline_outside=False,
                              holes=self._bolts)


class CircularSpline(BasePartObject):
    """The CS ring: its plan extruded once by the face width (z = 0 .. b)."""

    def __init__(self, analysis, dims, check: bool = True, mode=None, sectors: bool = True):
        # check=False only for timing the construction alone (benchmarks)
        solid = _extrude_plan(self, CircularSplinePlan(analysis, dims), dims.face_width,
                              "circular spline", "circular spline (circular_spline.face_width)",
                              check, ("z", "module", "pitch_radius", "root_radius", "tip_radius",
                                      "outer_radius", "outline_check", "exact_spline"), sectors)
        self.dims = dims
        super().__init__(Solid(solid))
        self.label = "circular_spline"
        self.color = COLORS["circular_spline"]


# ----------------------------------------------------------------------------------------------
# wave generator


CAM_TOLERANCE = 1e-6   # mm: largest distance of the exact offset curve from its biarcs


def cam_outline(model, offset: float, tol: float = CAM_TOLERANCE):
    """The deformed neutral curve offset inward by ``offset``, as a closed G1 chain of arcs
    (biarcs, subdivided until the exact offset curve lies within ``tol``), counter-clockwise;
    returns (pieces, largest deviation)."""
    point, tangent = offset_curve(model, offset)
    pieces, err = biarc_outline(point, tangent, 0.0, 2 * math.pi, tol)
    return _ccw(pieces), err


class WaveGeneratorCam(BasePartObject):
    """The elliptical cam: the deformed neutral curve offset inward by ``ds`` (where the FS
    bore lies) and the bearing's radial section, as G1 arcs within 1 um of the exact offset curve
    (no splines, so the cam mesh and STEP stay light), with a central bore; extruded once by
    the WG width (z = 0 .. width). Major axis along +y."""

    def __init__(self, analysis, dims, mode=None):
        model = analysis.kinematics.model
        pieces, err = cam_outline(model, dims.cam_offset)
        self.outline_check = check_outline(pieces, "wave generator cam outline")
        with K.kernel_step("wave generator cam (wave_generator.bearing_section, "
                           "bore_diameter, width)"):
            outer = K.outline_wire(pieces)
            face = K.planar_face(outer, [K.circle_wire(dims.bore_diameter / 2, ccw=False)])
            solid = K.single_solid(K.prism(face, dims.width), "wave generator cam")
        self.volume_brep = K.check_valid(solid, "wave generator cam")
        self.profile_error = err
        self.pieces = pieces
        self.major_radius = dims.cam_max_radius
        self.minor_radius = dims.cam_min_radius
        self.bore_radius = dims.bore_diameter / 2
        self.width = dims.width
        super().__init__(Solid(solid))
        self.label = "wave_generator_cam"
        self.color = COLORS["wave_generator"]


class WaveGeneratorBearing(BasePartObject):
    """The flexible bearing as a simple ring: from the cam out to the deformed FS bore (the
    neutral curve offset inward by ds)."""

    def __init__(self, analysis, dims, mode=None):
        model = analysis.kinematics.model
        outer_p, e1 = cam_outline(model, dims.offset_fs_bore)
        inner_p, e2 = cam_outline(model, dims.cam_offset)
        check_outline(outer_p, "wave generator bearing outline")
        with K.kernel_step("wave generator bearing ring (wave_generator.bearing_section)"):
            outer = K.outline_wire(outer_p)
            inner = K.outline_wire(K.reverse_pieces(inner_p))
            face = K.planar_face(outer, [inner])
            solid = K.single_solid(K.prism(face, dims.width), "wave generator bearing")
        self.volume_brep = K.check_valid(solid, "wave generator bearing")
        self.profile_error = max(e1, e2)
        self.section = dims.bearing_section
        super().__init__(Solid(solid))
        self.label = "wave_generator_bearing"
        self.color = COLORS["bearing"]


def build_parts(analysis, dims, progress=None, names=PART_NAMES):
    """Build the parts ``names`` (all three by default); returns dict name -> build123d part
    (``wave_generator`` is a Compound of cam and bearing ring when the ring is modelled)."""
    import time

    from build123d import Compound

    say = progress or (lambda *_: None)
    out = {}
    t = time.perf_counter()
    if "flexspline" in names:
        out["flexspline"] = Flexspline(analysis, dims.flexspline)
        say(f"  flexspline: {out['flexspline'].z} teeth, valid, {time.perf_counter() - t:.2f} s")
    t = time.perf_counter()
    if "circular_spline" in names:
        out["circular_spline"] = CircularSpline(analysis, dims.circular_spline)
        say(f"  circular spline: {out['circular_spline'].z} teeth, valid, "
            f"{time.perf_counter() - t:.2f} s")
    if "wave_generator" not in names:
        return out
    t = time.perf_counter()
    cam = WaveGeneratorCam(analysis, dims.wave_generator)
    if dims.wave_generator.bearing_ring:
        ring = WaveGeneratorBearing(analysis, dims.wave_generator)
        wg = Compound(children=[cam, ring], label="wave_generator")
    else:
        wg = Compound(children=[cam], label="wave_generator")
    wg.color = COLORS["wave_generator"]
    wg.cam = cam
    wg.bearing = ring if dims.wave_generator.bearing_ring else None
    out["wave_generator"] = wg
    say(f"  wave generator: cam{' + bearing ring' if dims.wave_generator.bearing_ring else ''}"
        f", valid, {time.perf_counter() - t:.2f} s")
    return out
