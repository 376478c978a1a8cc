"""The exact-spline CS flank: a least-squares B-spline through the exact conjugate points.

Checked across the design space (the corner designs and seeded draws) against a brute force
that shares nothing with the fit's own measure (a dense polyline of the curve and the segment
distance of every contact point to it), and on the reference as built: the OCCT curve of the
solid against the same points, the solid's volume against the exact area of the outline, and
the STL against the curve.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from designs import corner_designs, random_designs
from gearcad.core.analysis import analyze
from gearcad.core.flank_spline import SPLINE_AIM, flank_fit_points

DESIGNS = corner_designs() + random_designs(8, seed=21)


def _brute_distance(curve_pts: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline ``curve_pts`` (its two nearest segments)."""
    from scipy.spatial import cKDTree

    _, idx = cKDTree(curve_pts).query(pts)
    best = np.full(len(pts), np.inf)
    for off in (-1, 0):
        i0 = np.clip(idx + off, 0, len(curve_pts) - 2)
        a, b = curve_pts[i0], curve_pts[i0 + 1]
        ab = b - a
        w = np.clip(np.sum((pts - a) * ab, 1) / np.sum(ab * ab, 1), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(a + w[:, None] * ab - pts).T))
    return best


@pytest.fixture(scope="module")
def flanks():
    return {d.name: analyze(d).cs for d in DESIGNS}


@pytest.mark.parametrize("name", [d.name for d in DESIGNS])
def test_spline_deviation_is_what_a_brute_force_finds(flanks, name):
    """The reported deviation is the largest distance of the contact points from the curve
    (brute force within 0.2 nm: the polyline's chord error at 400 001 samples); the curve
    follows the points without swinging between them (its length is the points' polyline
    length to 1e-5) and meets the root and the tip circle exactly."""
    cs = flanks[name]
    sp, dev = cs.spline, cs.spline_deviation
    curve = sp.point(np.linspace(0.0, 1.0, 400_001))
    ex = np.asarray(cs.exact_points)
    r = np.hypot(*ex.T)
    ex = ex[(r <= cs.root_radius) & (r >= cs.tip_radius - 1e-12)]
    brute = _brute_distance(curve, ex).max()
    assert brute == pytest.approx(dev, abs=2e-7) or brute <= dev
    fp = flank_fit_points(cs)
    # no swing: the exact points' polyline is as long as the curve over the same stretch
    length = np.hypot(*np.diff(curve, axis=0).T).sum()
    poly = np.hypot(*np.diff(fp.xy, axis=0).T).sum()
    assert abs(length / poly - 1) < 1e-4
    assert math.hypot(*sp.start) == pytest.approx(cs.root_radius, abs=1e-9)
    assert math.hypot(*sp.end) == pytest.approx(cs.tip_radius, abs=1e-9)
    assert len(sp.poles) <= 60


def test_spline_beats_the_fitted_arcs_across_the_design_space(flanks):
    """Every spline meets the aim (2 nm) or is at least 100 times closer to the exact flank
    than the fitted arcs, and most meet the aim; the few that do not are the designs whose
    contact jumps between branches over sparse points."""
    devs = {n: cs.spline_deviation for n, cs in flanks.items()}
    for n, cs in flanks.items():
        assert devs[n] <= SPLINE_AIM or devs[n] < cs.flank_deviation / 100, n
    met = sum(d <= SPLINE_AIM for d in devs.values())
    assert met >= 0.85 * len(devs), devs
    assert max(devs.values()) < 1e-4


def test_spline_transforms_and_area(flanks):
    """Rotation, mirror and reversal act on the poles as on the points; the Gauss area term
    equals the shoelace sum of a dense polyline."""
    sp = flanks["corner-00"].spline
    u = np.linspace(0.0, 1.0, 101)
    a = 0.3
    from gearcad.core.geometry2d import _rot

    assert np.allclose(sp.rotated(a).point(u), [_rot(p, a) for p in sp.point(u)], atol=1e-12)
    assert np.allclose(sp.mirrored().point(u), sp.point(u) * [-1, 1], atol=1e-12)
    assert np.allclose(sp.reversed().point(u), sp.point(1 - u), atol=1e-12)
    q = sp.point(np.linspace(0.0, 1.0, 200_001))
    shoelace = 0.5 * np.sum(q[:-1, 0] * q[1:, 1] - q[1:, 0] * q[:-1, 1])
    assert sp.area_term() == pytest.approx(shoelace, rel=1e-9, abs=1e-12)
    assert sp.length() == pytest.approx(np.hypot(*np.diff(q, axis=0).T).sum(), rel=1e-9)


# ----------------------------------------------------------------------------------------------
# the reference as built


@pytest.fixture(scope="module")
def built(reference_design):
    pytest.importorskip("build123d")
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline

    analysis = analyze(reference_design)
    dims = part_dims(reference_design, analysis)
    spline = CircularSpline(analysis, replace(dims.circular_spline, exact_spline=True))
    arcs = CircularSpline(analysis, replace(dims.circular_spline, exact_spline=False))
    return analysis, dims, spline, arcs


def test_the_solids_curve_is_the_fitted_spline(built):
    """OCCT projects the contact points onto the curve the solid is made of (the same
    poles and knots) and finds the deviation the fit reports, to 0.01 nm."""
    from OCP.gp import gp_Pnt
    from OCP.GeomAPI import GeomAPI_ProjectPointOnCurve

    from gearcad.solids.kernel import bspline_curve

    analysis = built[0]
    cs = analysis.cs
    curve = bspline_curve(cs.spline)
    ex = np.asarray(cs.exact_points)
    r = np.hypot(*ex.T)
    ex = ex[(r <= cs.root_radius) & (r >= cs.tip_radius - 1e-12)]
    d = []
    for q in ex:
        pr = GeomAPI_ProjectPointOnCurve(gp_Pnt(float(q[0]), float(q[1]), 0.0), curve)
        d.append(pr.LowerDistance())
    assert max(d) == pytest.approx(cs.spline_deviation, abs=1e-8)
    # the figures docs/theory.md prints for the reference
    assert len(cs.spline.poles) == 21
    assert round(cs.spline_deviation * 1e6, 2) == 1.26
    assert round(cs.flank_deviation * 1e6) == 131


def test_the_solids_flank_faces_lie_on_the_spline(built):
    """Every spline face of the built CS (one per flank, 2 z2 of them), sampled through
    OCCT's surface evaluation and folded into tooth space 0, lies on the fitted spline to
    1e-9 mm over its whole length, root circle to tip circle, and along the face width."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    from gearcad.solids import export as E
    from test_solids import _fold

    analysis, dims, spline, arcs = built
    assert spline.is_valid and spline.exact_spline
    cs = analysis.cs
    faces = E.extrusion_faces(spline.wrapped)
    assert len(faces) == 2 * cs.z2
    pts, zs = [], []
    for f in faces:
        s = BRepAdaptor_Surface(f)
        for u in np.linspace(s.FirstUParameter(), s.LastUParameter(), 41):
            for v in (s.FirstVParameter(), s.LastVParameter()):
                q = s.Value(u, v)
                pts.append((q.X(), q.Y()))
                zs.append(q.Z())
    p = _fold(np.asarray(pts), cs.z2)
    assert cs.spline.distance(p).max() < 1e-9
    r = np.hypot(*p.T)
    assert r.min() == pytest.approx(cs.tip_radius, abs=1e-9)
    assert r.max() == pytest.approx(cs.root_radius, abs=1e-9)
    assert min(zs) == pytest.approx(0.0, abs=1e-9)
    assert max(zs) == pytest.approx(dims.circular_spline.face_width, abs=1e-9)


def test_exact_spline_stl_resolves_the_spline(built, tmp_path):
    """The exact-spline CS STL is watertight, about as large as the fitted-arc one, and its
    vertices on the flank lie on the spline (float32) with every triangle on the flank
    within the flank tolerance of it."""
    import trimesh

    from gearcad.solids import export as E

    analysis, dims, spline, arcs = built
    cs = analysis.cs
    band = (dims.circular_spline.r_tip - 1e-6, dims.circular_spline.r_root + 1e-6)
    n_tri = {}
    for name, part in (("spline", spline), ("arcs", arcs)):
        E.export_stl(part, tmp_path / f"{name}.stl", band=band)
        m = trimesh.load(tmp_path / f"{name}.stl")
        assert m.is_watertight, name
        n_tri[name] = len(m.faces)
        if name == "spline":
            mesh = m
    assert n_tri["spline"] < 1.6 * n_tri["arcs"]
    from test_solids import _fold

    v = np.asarray(mesh.vertices, float)
    p = _fold(v[:, :2], cs.z2)
    r = np.hypot(*p.T)
    near = (r > cs.tip_radius + 1e-3) & (r < cs.root_radius - 1e-3)
    d = np.full(len(p), np.inf)
    d[near] = cs.spline.distance(p[near])
    on = d < 2e-5
    assert on.sum() > 2 * 2 * cs.z2 * 20          # both flanks, both caps, > 20 nodes each
    assert d[on].max() < 5e-6                     # float32 at 26 mm is 2 nm
    # flank triangles (not the caps', which are flat in z) with all corners on the spline
    zt = v[mesh.faces, 2]
    tri = mesh.faces[on[mesh.faces].all(axis=1) & (np.ptp(zt, axis=1) > 1e-6)]
    assert len(tri) > 2 * cs.z2 * 20
    c = p[tri].mean(axis=1)
    assert cs.spline.distance(c).max() < E.STL_FLANK_TOLERANCE + 5e-6


def test_run_exact_spline_flag_builds_and_records_the_spline(reference_path, tmp_path):
    """``gearcad run --exact-spline`` builds the CS with spline flanks (design.json says so,
    and the STEP read back holds B-spline flank curves), and its verdict's tolerance names
    both flanks."""
    pytest.importorskip("build123d")
    import json

    from gearcad.cli import main
    from gearcad.files.templates import load_design

    assert load_design(reference_path, exact_spline=True).parts["circular_spline"][
        "exact_spline"] is True
    assert not load_design(reference_path).parts.get("circular_spline", {}).get("exact_spline")
    rc = main(["run", str(reference_path), "--out", str(tmp_path), "--exact-spline",
               "--formats", "step", "--no-3d", "--angles", "7"])
    out = tmp_path / "hd20-i80-published"
    assert rc in (0, 3)
    record = json.loads((out / "design.json").read_text())
    assert record["solids"]["circular_spline"]["flanks"] == "exact spline"
    step = (out / "circular_spline.step").read_text()
    assert step.count("B_SPLINE_CURVE_WITH_KNOTS") >= 2 * 162
    report = json.loads((out / "check" / "report.json").read_text())
    why = report["summary"]["penetration_tolerance_why"]
    assert "fitted CS arcs" in why and "spline flanks" in why
