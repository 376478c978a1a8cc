"""Tooth counts 100, 160, 200 and 320 (z2 = z1 + 2, the reference tooth and module) all give
valid toothed solids; the hat-type flexspline and the exact-spline CS build valid too. Only the
toothed rims and rings are built here (the full parts are tested on the reference)."""

from __future__ import annotations

import math
import tomllib

import pytest

pytest.importorskip("build123d")


def _design(reference_path, z1, **sections):
    from gearcad.core.design import design_from_dict

    raw = tomllib.loads(reference_path.read_text())
    raw["gear"]["z_flexspline"] = z1
    raw["gear"]["z_circular_spline"] = z1 + 2
    raw["name"] = f"family-z{z1}"
    for sec, keys in sections.items():
        raw.setdefault(sec, {}).update(keys)
    return design_from_dict(raw)


def _count_cylinders(shape, radius):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Cylinder

    n = 0
    for f in shape.faces():
        s = BRepAdaptor_Surface(f.wrapped)
        if s.GetType() == GeomAbs_Cylinder and abs(s.Cylinder().Radius() - radius) < 1e-9:
            n += 1
    return n


@pytest.mark.parametrize("z1", [100, 160, 200, 320])
def test_tooth_counts_build_valid_rims_and_rings(reference_path, z1):
    from gearcad.core.analysis import analyze
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline, FlexsplineRim

    design = _design(reference_path, z1)
    analysis = analyze(design, samples=401)
    assert analysis.cs.gap <= design.max_arc_gap
    dims = part_dims(design, analysis)
    rim = FlexsplineRim(analysis, dims.flexspline)
    ring = CircularSpline(analysis, dims.circular_spline)
    assert rim.is_valid and ring.is_valid
    assert _count_cylinders(rim, design.tooth.rho_a) == 2 * z1
    assert _count_cylinders(ring, analysis.cs.concave.radius) == 2 * (z1 + 2)
    # rim volume: between the bore and the root circle, plus the teeth (positive, bounded)
    b = dims.flexspline.face_width
    inner = math.pi * (dims.flexspline.r_root ** 2 - dims.flexspline.r_bore ** 2) * b
    outer = math.pi * (dims.flexspline.r_tip ** 2 - dims.flexspline.r_bore ** 2) * b
    assert inner < rim.volume < outer
    assert rim.outline_check.max_gap < 1e-12 and ring.outline_check.max_gap < 1e-12


def test_hat_type_flexspline_is_valid(reference_path):
    from gearcad.core.analysis import analyze
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import Flexspline

    design = _design(reference_path, 100, flexspline={"type": "hat"})
    analysis = analyze(design, samples=401)
    dims = part_dims(design, analysis)
    fs = Flexspline(analysis, dims.flexspline)
    assert fs.is_valid and fs.type == "hat"
    bb = fs.bounding_box()
    assert bb.max.X == pytest.approx(dims.flexspline.hub_diameter / 2, abs=1e-6)
    assert bb.max.Z == pytest.approx(dims.flexspline.length, abs=1e-6)


def test_exact_spline_cs_is_valid_and_close_to_the_fitted_arcs(reference_path):
    """The exact-spline CS differs from the fitted-arc CS by the fit deviation only: the
    volume difference is below (flank area) * (largest fit deviation)."""
    from gearcad.core.analysis import analyze
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline

    design = _design(reference_path, 160, circular_spline={"exact_spline": True})
    analysis = analyze(design)
    dims = part_dims(design, analysis)
    spline = CircularSpline(analysis, dims.circular_spline)
    assert spline.is_valid and spline.exact_spline
    from dataclasses import replace

    arcs = CircularSpline(analysis, replace(dims.circular_spline, exact_spline=False))
    flank_len = math.dist(analysis.cs.p_root, analysis.cs.p_tip) * 1.2
    area = 2 * design.z2 * flank_len * dims.circular_spline.face_width
    dev = max(analysis.cs.concave.max_deviation, analysis.cs.convex.max_deviation) + 2e-3
    assert abs(spline.volume - arcs.volume) < area * dev


def _profile_polygon(segments, n=4000):
    """Dense polygon of an (r, z) profile; arcs through their three points."""
    import numpy as np

    pts = []
    for s in segments:
        if s[0] == "line":
            pts.append(np.asarray(s[1]))
            continue
        p0, pm, p1 = (np.asarray(q, float) for q in s[1:])
        # circle through three points
        a = 2 * np.array([pm - p0, p1 - p0])
        b = np.array([pm @ pm - p0 @ p0, p1 @ p1 - p0 @ p0])
        c = np.linalg.solve(a, b)
        r = np.hypot(*(p0 - c))
        t0, tm, t1 = (math.atan2(*(q - c)[::-1]) for q in (p0, pm, p1))
        sweep = (t1 - t0 + math.pi) % (2 * math.pi) - math.pi
        t = t0 + np.linspace(0, sweep, n)[:-1]
        pts.extend(c + r * np.column_stack([np.cos(t), np.sin(t)]))
    return np.array(pts)


@pytest.mark.parametrize("kind", ["cup", "hat"])
def test_flexspline_volume_is_rim_plus_pappus_body_minus_holes(reference_path, kind):
    """The glued FS equals the toothed rim plus the body of revolution (Pappus on the (r, z)
    profile) minus the bolt holes: the fuse neither loses nor doubles material."""
    import numpy as np

    from gearcad.core.analysis import analyze
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import Flexspline, _fs_body_profile

    design = _design(reference_path, 100, flexspline={"type": kind})
    analysis = analyze(design, samples=401)
    f = part_dims(design, analysis).flexspline
    fs = Flexspline(analysis, f)
    p = _profile_polygon(_fs_body_profile(f))
    r, z = p[:, 0], p[:, 1]
    r1, z1 = np.roll(r, -1), np.roll(z, -1)
    first_moment = abs(np.sum((r + r1) * (r * z1 - r1 * z)) / 6)     # integral of r dA
    body = 2 * math.pi * first_moment
    holes = f.bolt_count * math.pi * (f.bolt_hole_diameter / 2) ** 2 * f.hub_thickness
    rim = fs.rim.plan.area * f.face_width
    assert fs.volume == pytest.approx(rim + body - holes, rel=2e-6)
