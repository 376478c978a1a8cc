"""Tooth data and the measurement over / between balls, against an independent construction:
the flank chain as a dense shapely polyline (both flanks of the space), and the ball centre on
the space's axis found by bisection of the shapely distance."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from gearcad.core.geometry2d import chain_points
from gearcad.core.tooth_data import fs_right_flank, tooth_data


def _rot(pts, ang):
    c, s = math.cos(ang), math.sin(ang)
    return pts @ np.array([[c, s], [-s, c]])      # clockwise by ang


def _shapely_ball(flank_pts, axis_angle, rho, lo, hi, internal):
    """Both flanks of the space as shapely lines; the centre radius where the ball touches."""
    right = LineString(flank_pts)
    u = np.array([math.sin(axis_angle), math.cos(axis_angle)])
    # the other flank: the mirror image about the space's axis
    n = np.array([u[1], -u[0]])
    mir = flank_pts - 2 * np.outer(flank_pts @ n, n)
    left = LineString(mir)

    def gap(s):
        p = Point(*(s * u))
        return min(p.distance(right), p.distance(left)) - rho

    a, b = lo, hi
    ga = gap(a)
    for _ in range(200):
        m = 0.5 * (a + b)
        gm = gap(m)
        if (gm > 0) == (ga > 0):
            a, ga = m, gm
        else:
            b = m
    s = 0.5 * (a + b)
    p = Point(*(s * u))
    assert abs(p.distance(right) - p.distance(left)) < 1e-9
    return s


@pytest.fixture(scope="module")
def data(exact_analysis):
    return tooth_data(exact_analysis)


def test_cs_measurement_between_balls_matches_shapely(exact_analysis, data):
    a, cs = exact_analysis, data["circular_spline"]
    pts = chain_points(a.cs.flank_chain(), chord_tol=1e-9)
    rho = cs["ball_diameter_mm"] / 2
    # from the centre outwards: the ball is stopped by the narrowing space
    s = _shapely_ball(pts, 0.0, rho, cs["ball"]["ball_center_radius_mm"] - 0.05,
                      cs["ball"]["ball_center_radius_mm"] + 0.05, True)
    assert 2 * s - 2 * rho == pytest.approx(cs["measurement_between_balls_mm"], abs=1e-4 * 1e-3)
    assert abs(cs["ball"]["contact_radius_mm"] - a.design.r_p2) < 0.02


def test_fs_measurement_over_balls_matches_shapely(exact_analysis, data):
    a, fs = exact_analysis, data["flexspline"]
    pts = chain_points(fs_right_flank(a.profile, a.design.r_m), chord_tol=1e-9)
    rho = fs["ball_diameter_mm"] / 2
    s0 = fs["ball"]["ball_center_radius_mm"]
    s = _shapely_ball(pts, math.pi / a.design.z1, rho, s0 + 0.05, s0 - 0.05, False)
    assert 2 * s + 2 * rho == pytest.approx(fs["measurement_over_balls_mm"], abs=1e-4 * 1e-3)
    assert abs(fs["ball"]["contact_radius_mm"] - a.design.r_p1) < 0.02


def test_odd_tooth_count_takes_the_documented_correction(exact_analysis):
    from gearcad.core.tooth_data import ball_measurement

    a = exact_analysis
    chain = a.cs.flank_chain()
    even = ball_measurement(chain, 0.0, 162, True, a.design.r_p2, a.cs.tip_radius * 0.98,
                            a.cs.root_radius)
    odd = ball_measurement(chain, 0.0, 163, True, a.design.r_p2, a.cs.tip_radius * 0.98,
                           a.cs.root_radius)
    s, dball = even["ball_center_radius_mm"], even["ball_diameter_mm"]
    assert odd["measurement_mm"] == pytest.approx(2 * s * math.cos(math.pi / 326) - dball,
                                                  abs=1e-12)


def test_tooth_data_fields(exact_analysis, data):
    d = exact_analysis.design
    fs, cs = data["flexspline"], data["circular_spline"]
    assert fs["teeth"] == d.z1 and cs["teeth"] == d.z2
    assert fs["pitch_diameter_mm"] == pytest.approx(d.module * d.z1)
    assert cs["root_diameter_mm"] == pytest.approx(2 * exact_analysis.cs.root_radius)
    assert cs["concave_arc"]["radius_mm"] == exact_analysis.cs.concave.radius
    # the CS tooth and space share the pitch
    assert (cs["tooth_thickness_arc_mm"] + cs["space_width_arc_mm"]
            == pytest.approx(math.pi * d.module))
    assert 0 < fs["tooth_thickness_arc_mm"] < math.pi * d.module


def _other_designs():
    from designs import corner_designs

    c = corner_designs()
    return [c[5], c[2]]          # three lobes (z2 odd), the ellipse model


@pytest.mark.parametrize("design", _other_designs(), ids=["three-lobe", "ellipse"])
def test_ball_measurements_of_a_three_lobe_and_an_ellipse_design(design):
    """Beyond the reference: both measurements against the shapely construction, with the
    odd-count correction cos(pi / 2z) where the tooth count is odd."""
    import gearcad

    a = gearcad.analyze(design)
    data = tooth_data(a)
    fs, cs = data["flexspline"], data["circular_spline"]
    rho = cs["ball_diameter_mm"] / 2
    s0 = cs["ball"]["ball_center_radius_mm"]
    s = _shapely_ball(chain_points(a.cs.flank_chain(), chord_tol=1e-9), 0.0, rho, s0 - 0.05,
                      s0 + 0.05, True)
    fac = 1.0 if design.z2 % 2 == 0 else math.cos(math.pi / (2 * design.z2))
    assert 2 * s * fac - 2 * rho == pytest.approx(cs["measurement_between_balls_mm"],
                                                  abs=1e-7)
    rho = fs["ball_diameter_mm"] / 2
    s0 = fs["ball"]["ball_center_radius_mm"]
    s = _shapely_ball(chain_points(fs_right_flank(a.profile, design.r_m), chord_tol=1e-9),
                      math.pi / design.z1, rho, s0 + 0.05, s0 - 0.05, False)
    fac = 1.0 if design.z1 % 2 == 0 else math.cos(math.pi / (2 * design.z1))
    assert 2 * s * fac + 2 * rho == pytest.approx(fs["measurement_over_balls_mm"], abs=1e-7)
    assert abs(cs["ball"]["contact_radius_mm"] - design.r_p2) < 0.05


@pytest.mark.parametrize("design", _other_designs(), ids=["three-lobe", "ellipse"])
def test_build_writes_shop_files_for_a_three_lobe_and_an_ellipse_design(design, tmp_path):
    """`gearcad build --formats drawing,cutting` for designs other than the reference: the
    drawing's table holds tooth_data.json's measurement, the wire-EDM contour closes."""
    pytest.importorskip("build123d")
    import json

    import ezdxf
    import gearcad
    from gearcad.solids.build import build_all
    from gearcad.solids.drawing import table_rows

    a = gearcad.analyze(design)
    out = tmp_path / design.name
    build_all(design, a, out, formats=("drawing", "cutting"), progress=None)
    data = json.loads((out / "tooth_data.json").read_text())
    for part in ("flexspline", "circular_spline"):
        svg = (out / f"{part}_drawing.svg").read_text()
        assert (out / f"{part}_drawing.pdf").read_bytes()[:5] == b"%PDF-"
        for label, value in table_rows(part, data):
            assert value.replace("±", "&#177;") in svg or value in svg, (part, label)
    doc = ezdxf.readfile(str(out / "cs_space_cut.dxf"))
    ends = []
    for e in doc.modelspace():
        if e.dxf.layer != "CS_SPACE_CUT":
            continue
        if e.dxftype() == "LINE":
            ends += [np.array(e.dxf.start)[:2], np.array(e.dxf.end)[:2]]
        else:
            c, r = np.array(e.dxf.center)[:2], e.dxf.radius
            for ang in (e.dxf.start_angle, e.dxf.end_angle):
                t = math.radians(ang)
                ends.append(c + r * np.array([math.cos(t), math.sin(t)]))
    pts = np.array(ends)
    assert len(pts) >= 8
    for q in pts:
        assert (np.hypot(*(pts - q).T) < 1e-6).sum() == 2
