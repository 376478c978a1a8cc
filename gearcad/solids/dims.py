"""Part dimensions: template keys -> resolved numbers, with defaults derived from the gear size
and the cross-key checks (no CAD import here).

``d1 = m z1`` is the FS pitch diameter, ``d2 = m z2`` the CS pitch diameter. The FS rim's bore
sits ``ds`` below the neutral line (the neutral line runs mid-rim, docs/theory.md section 3), so the
bore radius is ``r_m - ds`` and the rim under the teeth is ``|D| - (r_m - ds)`` thick (about
``2 ds``). Every check raises a one-line :class:`~gearcad.core.errors.DesignError` naming the key and
the limit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from gearcad.core.design import Design, flexspline_axial
from gearcad.core.errors import DesignError
from gearcad.core.profile import ToothProfile


@dataclass(frozen=True)
class FlexsplineDims:
    type: str
    face_width: float
    r_root: float            # root circle through D, centred on the gear axis
    r_tip: float             # tip circle through A
    r_bore: float            # r_m - ds
    wall_thickness: float
    length: float
    fillet_radius: float
    diaphragm_thickness: float
    hub_diameter: float
    hub_bore_diameter: float
    hub_thickness: float
    bolt_count: int
    bolt_circle_diameter: float
    bolt_hole_diameter: float

    @property
    def rim_thickness(self) -> float:
        return self.r_root - self.r_bore

    @property
    def r_wall_outer(self) -> float:
        return self.r_bore + self.wall_thickness

    @property
    def outer_fillet_radius(self) -> float:
        """Radius of the outside of the bend, tangent to the outer wall and the outer face."""
        return self.fillet_radius + 0.5 * (self.wall_thickness + self.diaphragm_thickness)


@dataclass(frozen=True)
class CircularSplineDims:
    face_width: float
    r_root: float
    r_tip: float
    outer_diameter: float
    bolt_count: int
    bolt_circle_diameter: float
    bolt_hole_diameter: float
    exact_spline: bool


@dataclass(frozen=True)
class WaveGeneratorDims:
    width: float
    bearing_section: float
    bore_diameter: float
    bearing_ring: bool
    offset_fs_bore: float    # ds: neutral curve -> FS bore (the same as neutral line -> root line)
    cam_offset: float        # ds + bearing_section: neutral curve -> cam
    cam_min_radius: float    # smallest radius of the cam profile (minor axis)
    cam_max_radius: float


#: the three parts, in the order of the assembly and of every per-part file and record
PART_NAMES = ("flexspline", "circular_spline", "wave_generator")


@dataclass(frozen=True)
class PartDims:
    flexspline: FlexsplineDims
    circular_spline: CircularSplineDims
    wave_generator: WaveGeneratorDims

    def as_dict(self) -> dict:
        return {"flexspline": asdict(self.flexspline),
                "circular_spline": asdict(self.circular_spline),
                "wave_generator": asdict(self.wave_generator)}


def _fail(section: str, key: str, value, why: str):
    raise DesignError(f"{section}.{key} = {value:.6g}: {why}")


def _or(v, default):
    return default if v is None else v


def _check_bolts(sec: str, n: int, r_in: float, r_out: float, bcd: float, dh: float,
                 inner: str, outer: str):
    """Bolt holes must lie inside the ring r_in..r_out (with a wall of 10 % of the hole) and
    must not overlap each other."""
    if n == 0:
        return
    margin = 0.1 * dh
    if bcd / 2 + dh / 2 + margin > r_out:
        _fail(sec, "bolt_circle_diameter", bcd,
              f"the bolt holes (diameter {dh:.4g}) reach outside the {outer} "
              f"(radius {r_out:.4g}); largest bolt circle {2 * (r_out - dh / 2 - margin):.4g} mm")
    if bcd / 2 - dh / 2 - margin < r_in:
        _fail(sec, "bolt_circle_diameter", bcd,
              f"the bolt holes (diameter {dh:.4g}) reach inside the {inner} "
              f"(radius {r_in:.4g}); smallest bolt circle {2 * (r_in + dh / 2 + margin):.4g} mm")
    if n > 1 and 2 * (bcd / 2) * math.sin(math.pi / n) < dh * 1.1:
        _fail(sec, "bolt_count", n, f"{n} holes of diameter {dh:.4g} overlap on the bolt "
                                    f"circle {bcd:.4g} mm")


def flexspline_dims(design: Design, profile: ToothProfile) -> FlexsplineDims:
    p = design.parts.get("flexspline", {})
    sec = "flexspline"
    d1 = 2 * design.r_p1
    ds = design.tooth.ds
    r_root = design.r_m + ds              # the rim between teeth (docs/solids.md)
    r_tip = float(math.hypot(profile.A[0], profile.A[1] + design.r_m))
    r_bore = design.r_m - ds
    rim = r_root - r_bore
    kind = p.get("type", "cup") or "cup"
    b, L = flexspline_axial(design)
    tw = _or(p.get("wall_thickness"), 0.6 * rim)
    if tw >= rim:
        _fail(sec, "wall_thickness", tw, f"must be below the rim thickness {rim:.4g} mm "
                                         f"(root radius {r_root:.4g} - bore radius {r_bore:.4g})")
    rf = _or(p.get("fillet_radius"), 0.06 * d1)
    td = _or(p.get("diaphragm_thickness"), tw)
    th = _or(p.get("hub_thickness"), 0.08 * d1)
    r_out = r_bore + tw
    ro = rf + 0.5 * (tw + td)
    straight = L - td - rf - b
    if straight <= 0:
        _fail(sec, "length", L, f"leaves no straight wall between the rim and the fillet: must "
                                f"exceed {b + td + rf:.4g} mm (face_width + diaphragm_thickness "
                                f"+ fillet_radius)")
    if kind == "cup":
        hd = _or(p.get("hub_diameter"), 0.4 * d1)
        hb = _or(p.get("hub_bore_diameter"), 0.16 * d1)
        if hd / 2 >= r_bore - rf:
            _fail(sec, "hub_diameter", hd, f"the hub must end inside the fillet: at most "
                                           f"{2 * (r_bore - rf):.4g} mm (2 (bore radius - "
                                           f"fillet_radius))")
        if hb >= hd:
            _fail(sec, "hub_bore_diameter", hb, f"must be below hub_diameter = {hd:.4g} mm")
        if th <= td:
            _fail(sec, "hub_thickness", th, f"must exceed diaphragm_thickness = {td:.4g} mm")
        if L - th <= b:
            _fail(sec, "hub_thickness", th, f"the hub reaches into the toothed rim: at most "
                                            f"{L - b:.4g} mm (length - face_width)")
        if r_out - ro <= hb / 2:
            _fail(sec, "fillet_radius", rf, "the outer bend reaches the hub bore")
    else:
        hd = _or(p.get("hub_diameter"), 1.4 * d1)
        hb = _or(p.get("hub_bore_diameter"), 1.2 * d1)
        if hb / 2 <= r_out + rf:
            _fail(sec, "hub_bore_diameter", hb, f"the flange must begin beyond the fillet: at "
                                                f"least {2 * (r_out + rf):.4g} mm")
        if hd <= hb:
            _fail(sec, "hub_diameter", hd, f"must exceed hub_bore_diameter = {hb:.4g} mm")
        if th <= td:
            _fail(sec, "hub_thickness", th, f"must exceed diaphragm_thickness = {td:.4g} mm")
        if L - th <= b:
            _fail(sec, "hub_thickness", th, f"the flange reaches down to the toothed rim: at "
                                            f"most {L - b:.4g} mm (length - face_width)")
    if L - ro <= b:
        _fail(sec, "fillet_radius", rf, f"the outer bend (radius {ro:.4g}) reaches the rim")
    n = p.get("bolt_count", 8)
    hub_w = (hd - hb) / 2
    dh = _or(p.get("bolt_hole_diameter"), 0.35 * hub_w)
    bcd = _or(p.get("bolt_circle_diameter"), (hd + hb) / 2)
    _check_bolts(sec, n, hb / 2, hd / 2, bcd, dh, "hub bore" if kind == "cup" else
                 "flange's inner edge", "hub" if kind == "cup" else "flange")
    return FlexsplineDims(type=kind, face_width=b, r_root=r_root, r_tip=r_tip, r_bore=r_bore,
                          wall_thickness=tw, length=L, fillet_radius=rf, diaphragm_thickness=td,
                          hub_diameter=hd, hub_bore_diameter=hb, hub_thickness=th, bolt_count=n,
                          bolt_circle_diameter=bcd, bolt_hole_diameter=dh)


def circular_spline_dims(design: Design, cs, fs_face_width: float) -> CircularSplineDims:
    p = design.parts.get("circular_spline", {})
    sec = "circular_spline"
    d2 = 2 * design.r_p2
    b = _or(p.get("face_width"), fs_face_width)
    od = _or(p.get("outer_diameter"), 1.3 * d2)
    if od / 2 <= cs.root_radius * 1.02:
        _fail(sec, "outer_diameter", od, f"must exceed the root circle by 2 %: at least "
                                         f"{2 * 1.02 * cs.root_radius:.4g} mm")
    n = p.get("bolt_count", 12)
    ring = od / 2 - cs.root_radius
    dh = _or(p.get("bolt_hole_diameter"), 0.35 * ring)
    bcd = _or(p.get("bolt_circle_diameter"), cs.root_radius + od / 2)
    _check_bolts(sec, n, cs.root_radius, od / 2, bcd, dh, "root circle", "outer diameter")
    return CircularSplineDims(face_width=b, r_root=cs.root_radius, r_tip=cs.tip_radius,
                              outer_diameter=od, bolt_count=n, bolt_circle_diameter=bcd,
                              bolt_hole_diameter=dh, exact_spline=bool(p.get("exact_spline")))


def wave_generator_dims(design: Design, model, fs_face_width: float) -> WaveGeneratorDims:
    """The cam is the deformed neutral curve offset inward by ds (to the FS bore) and by the
    bearing's radial section. Its smallest radius (on the minor axis) must leave room for the
    bore and a cam wall of at least a quarter of the bearing section."""
    p = design.parts.get("wave_generator", {})
    sec = "wave_generator"
    d1 = 2 * design.r_p1
    width = _or(p.get("width"), fs_face_width)
    bs = _or(p.get("bearing_section"), 0.06 * d1)
    bore = _or(p.get("bore_diameter"), 0.3 * d1)
    ds = design.tooth.ds
    g = np.linspace(0.0, model.period / 2, 721)
    rho = model.rho(g)
    rmin_neutral = float(rho.min())
    # curvature radius of the neutral curve at its flattest/most curved points bounds the offset
    rp, rpp = model.rho(g, 1), model.rho(g, 2)
    curv = np.abs(rho**2 + 2 * rp**2 - rho * rpp) / (rho**2 + rp**2) ** 1.5
    rc_min = float(1.0 / curv.max())
    off = ds + bs
    if off >= rc_min:
        _fail(sec, "bearing_section", bs, f"the cam offset ds + bearing_section must stay below "
                                          f"the neutral curve's smallest radius of curvature "
                                          f"{rc_min:.4g} mm")
    cam_min = rmin_neutral - off
    cam_max = float(rho.max()) - off
    wall = 0.25 * bs
    if bore / 2 + wall >= cam_min:
        _fail(sec, "bore_diameter", bore,
              f"the cam (minor radius {cam_min:.4g} mm after the bearing section {bs:.4g}) is "
              f"too narrow for the bore: at most {2 * (cam_min - wall):.4g} mm")
    return WaveGeneratorDims(width=width, bearing_section=bs, bore_diameter=bore,
                             bearing_ring=bool(p.get("bearing_ring", True)), offset_fs_bore=ds,
                             cam_offset=off, cam_min_radius=cam_min, cam_max_radius=cam_max)


def part_dims(design: Design, analysis) -> PartDims:
    from gearcad.core.deformation import make_model

    fs = flexspline_dims(design, analysis.profile)
    cs = circular_spline_dims(design, analysis.cs, fs.face_width)
    wg = wave_generator_dims(design, make_model(design), fs.face_width)
    return PartDims(fs, cs, wg)
