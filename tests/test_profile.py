"""FS double-arc profile: published checkpoints, normals, curvature, G1 derivation."""

import math

import numpy as np
import pytest

from gearcad.core.design import derive_g1_offsets, g1_residuals
from gearcad.core.profile import ToothProfile


@pytest.fixture(scope="module")
def profile(reference_design):
    return ToothProfile.from_design(reference_design)


def test_published_checkpoints(profile):
    # reference-design.md, 5 decimals
    for name, pub in {"A": (0.11186, 0.90000), "B": (0.17399, 0.73385),
                      "C": (0.18433, 0.68486), "D": (0.31172, 0.41500)}.items():
        got = getattr(profile, name)
        assert got == pytest.approx(pub, abs=6e-6), name
    assert profile.l1 == pytest.approx(0.17804, abs=6e-6)
    assert profile.l2 == pytest.approx(0.22811, abs=6e-6)
    assert profile.l3 == pytest.approx(0.52921, abs=6e-6)
    assert profile.l2 - profile.l1 == pytest.approx(0.05007, abs=6e-6)  # |BC| of rounded set


def test_profile_is_continuous_and_arc_length_parametrised(profile):
    s = np.linspace(0, profile.l3, 20001)
    r, t, n, k, seg = profile.evaluate(s)
    step = np.hypot(*np.diff(r, axis=0).T)
    # uniform arc length: chord = ds up to the curvature correction
    assert np.allclose(step, s[1] - s[0], rtol=1e-6)
    assert np.allclose(np.hypot(*t.T), 1.0) and np.allclose(np.hypot(*n.T), 1.0)
    assert np.allclose(np.sum(t * n, axis=1), 0.0, atol=1e-15)
    # finite-difference tangent agrees with the analytic one
    fd = np.diff(r, axis=0) / (s[1] - s[0])
    mid = 0.5 * (t[1:] + t[:-1])
    same = seg[1:] == seg[:-1]
    assert np.max(np.hypot(*(fd - mid)[same].T)) < 1e-8
    # the rounded published set kinks at B and C by (tangency miss) / |BC|, about 1.4 mrad
    kinks = np.arccos(np.clip(np.sum(t[1:][~same] * t[:-1][~same], axis=1), -1, 1))
    assert kinks.size == 2 and np.all(kinks < 2e-3)
    assert set(np.unique(seg)) == {0, 1, 2}
    assert np.all(k[seg == 0] > 0) and np.all(k[seg == 1] == 0) and np.all(k[seg == 2] < 0)
    assert r[0] == pytest.approx(profile.A) and r[-1] == pytest.approx(profile.D)


def test_normal_points_out_of_the_material(profile):
    s = np.linspace(0.001, profile.l3 - 0.001, 200)
    r, _, n, _, _ = profile.evaluate(s)
    inside = r - 1e-4 * n
    outside = r + 1e-4 * n
    assert np.all(profile.depth(inside[:, 0], inside[:, 1]) > 0)
    assert np.all(profile.depth(outside[:, 0], outside[:, 1]) < 0)
    # flank_x inverts the parametrisation
    assert np.allclose(profile.flank_x(r[:, 1]), r[:, 0], atol=1e-12)


def test_derived_offsets_are_exactly_g1(reference_design):
    t = reference_design.tooth
    tang, dbc = g1_residuals(reference_design.module, t)
    assert abs(tang) > 1e-5 and abs(dbc) > 1e-5  # the rounded published set is not G1
    d = derive_g1_offsets(reference_design.module, t)
    tang2, dbc2 = g1_residuals(reference_design.module, d)
    assert abs(tang2) < 1e-14 and abs(dbc2) < 1e-14
    p = ToothProfile.from_params(d, reference_design.module)
    assert p.l2 - p.l1 == pytest.approx(t.hl, abs=1e-14)
    ang = math.atan2(p.u_bc[0], -p.u_bc[1])
    assert ang == pytest.approx(t.delta_L, abs=1e-13)
    # the change is of the size of the published rounding
    assert abs(d.lf - t.lf) < 2e-4 and abs(d.Xf - t.Xf) < 2e-4


def test_no_straight_piece(reference_design):
    """hl = 0 with derived offsets: the arcs touch at B = C and the analysis still runs."""
    from dataclasses import replace

    from gearcad.core.analysis import analyze

    t = derive_g1_offsets(reference_design.module, replace(reference_design.tooth, hl=0.0))
    d = replace(reference_design, tooth=t)
    p = ToothProfile.from_design(d)
    assert p.l2 - p.l1 == pytest.approx(0.0, abs=1e-15)
    assert p.flank_x(np.array([p.B[1]]))[0] == pytest.approx(p.B[0], abs=1e-12)
    a = analyze(d, "exact", "envelope", 201)
    assert a.cs.concave.max_deviation < 1e-3
