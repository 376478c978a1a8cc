"""Issue 4: the exact 2D clearance engine and the backlash (theory.md section 6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from check_bruteforce import clearance_and_backlash, fs_side_s1, sample
from gearcad.clearance import ClearanceEngine, RegionSDF, sweep, tooth_phi
from gearcad.geometry2d import Arc, Line, rotate_chain
from gearcad.kinematics import make_kinematics


@pytest.fixture(scope="module")
def engine(reference_design, exact_analysis):
    a = exact_analysis
    return ClearanceEngine(a.profile, a.cs, make_kinematics(reference_design, "exact"))


@pytest.fixture(scope="module")
def reference_sweep(engine):
    return sweep(engine, 181)


def fit_deviation(cs) -> float:
    return max(f.max_deviation for f in (cs.concave, cs.convex) if f is not None)


def test_region_sdf_signs_and_corners():
    # material on the left of travel: a unit square traversed counter-clockwise, open at the end
    sq = [Line((0, 0), (1, 0)), Line((1, 0), (1, 1)), Line((1, 1), (0, 1)), Line((0, 1), (0, 0))]
    sdf = RegionSDF(sq)
    pts = np.array([[0.5, 0.5], [0.5, -0.25], [1.5, 1.5], [0.9, 0.5], [2.0, 0.5]])
    got = sdf(pts)
    assert got == pytest.approx([-0.5, 0.25, math.sqrt(0.5), -0.1, 1.0])
    # a clockwise arc (material outside the circle) and a reflex corner
    arc = [Arc((0.0, 0.0), 1.0, (-1.0, 0.0), (0.0, 1.0)), Line((0.0, 1.0), (1.0, 1.0))]
    sdf = RegionSDF(arc)
    assert sdf(np.array([[0.0, 0.5], [0.0, 1.5]])) == pytest.approx([0.5, -0.5])


def test_reference_exact_cs_penetrates_no_deeper_than_the_fit(reference_sweep, exact_analysis):
    """The exact CS is the envelope of the exactly moving FS: with exact conjugate points the
    clearance would be >= 0 everywhere. The CS is made of least-squares arcs through those
    points, so it may cut into the swept tooth by the arcs' largest deviation from the points
    (0.12 um on the reference), not more."""
    tol = fit_deviation(exact_analysis.cs)
    assert 5e-5 < tol < 2e-4
    sw = reference_sweep
    assert sw.both.min() >= -tol
    assert sw.both.min() < 0.5e-3          # and the flanks do touch: clearance of order 0.1 um
    assert sw.right.shape == (160, 181)


def test_w0_three_percent_larger_interferes_near_the_major_axis(reference_design,
                                                               exact_analysis):
    """A deeper deformation pushes the teeth near the major axis (full depth) into the
    conforming CS flank: micrometres of interference there, none out of mesh."""
    a = exact_analysis
    deeper = dataclasses.replace(reference_design, w0=1.03 * reference_design.w0)
    eng = ClearanceEngine(a.profile, a.cs, make_kinematics(deeper, "exact"))
    sw = sweep(eng, 91)
    tol = fit_deviation(a.cs)
    assert sw.both.min() < -2e-3                      # deeper than 2 um, 20x the tolerance
    bad = sw.both < -tol
    phi = np.abs(sw.phi[bad])
    assert phi.max() < 0.25                           # within ~6 teeth of the major axis
    k = np.unravel_index(np.argmin(sw.both), sw.both.shape)
    assert abs(sw.phi[k]) < 0.1                       # the deepest at full depth
    # which flank: the right flank where the tooth leaves the axis at positive phi, the
    # left flank at negative phi (mirror symmetry of the motion and the CS)
    assert (sw.phi[sw.right < -tol] > -0.1).all()
    assert (sw.phi[sw.left < -tol] < 0.1).all()
    out = np.abs(sw.phi) > 0.4
    assert sw.both[out].min() > 0


def test_backlash_first_ten_teeth_matches_brute_force(engine, reference_design, exact_analysis):
    """Against dense sampling of both outlines (10 nm), a k-d tree and the polar-angle gap:
    to 0.05 um, both flanks, normal clearance and circumferential backlash."""
    d, a = reference_design, exact_analysis
    phi = 2 * math.pi * np.arange(10) / d.z1
    bl = engine.backlash(phi)
    pose = engine.poses(phi)
    for i in range(10):
        pk = (pose.psi[i], pose.o2[0, i], pose.o2[1, i])
        for side, left in (("right", False), ("left", True)):
            c, b = clearance_and_backlash(a.profile, a.cs, pk, d.r_p1, left=left, h=1e-5)
            assert bl[f"clearance_{side}"][i] == pytest.approx(c, abs=5e-5), (i, side)
            assert bl[f"backlash_{side}"][i] == pytest.approx(b, abs=5e-5), (i, side)
    # reference-design.md: the working (right) flank within about +-1 um, the opposite flank
    # opening roughly linearly to about 0.034 mm at the tenth tooth
    assert np.abs(bl["backlash_right"]).max() < 1e-3
    assert bl["backlash_left"][9] == pytest.approx(0.034, abs=0.002)
    assert np.all(np.diff(bl["backlash_left"]) > 0)


def test_tooth_i_at_theta_is_tooth_0_at_the_shifted_phi(engine, reference_design,
                                                        exact_analysis):
    """Place tooth i in the CS frame directly (polar angle phi1 - theta, against the CS
    space i rotated into place) and measure by brute force: it must equal the engine's value
    for tooth 0 at phi = 2 pi i / z1 + (z2 / z1) theta in its space's frame."""
    d, a = reference_design, exact_analysis
    kin = make_kinematics(d, "exact")
    pitch2 = 2 * math.pi / d.z2
    side_r = fs_side_s1(a.profile, 1e-4)
    for i, theta in ((5, 0.05), (-7, 0.1), (100 - d.z1, 2.2), (30, 0.3)):
        phi = float(tooth_phi(d, [i], [theta])[0, 0])
        assert abs(phi) < math.pi / 2
        right, left = engine.clearance(engine.reduce(tooth_phi(d, [i % d.z1], [theta])))
        p = kin.pose_at_phi(phi)
        gamma = p.phi1[0] - theta                    # global polar angle of the origin
        psi = gamma + p.mu[0]
        c, s = math.cos(psi), math.sin(psi)
        cs_pts = np.vstack([sample(q, 1e-4) for k in (i - 1, i, i + 1)
                            for q in rotate_chain(a.cs.space_chain(), k * pitch2)])
        tree = cKDTree(cs_pts)
        for side, pts1, ref in (("right", side_r, right), ("left", side_r * [-1, 1], left)):
            x = pts1[:, 0] * c + pts1[:, 1] * s + p.rho[0] * math.sin(gamma)
            y = -pts1[:, 0] * s + pts1[:, 1] * c + p.rho[0] * math.cos(gamma)
            dist = tree.query(np.column_stack([x, y]))[0].min()
            if ref.item() > 2e-3:
                assert ref.item() == pytest.approx(dist, abs=5e-5), (i, theta, side)
            else:
                assert abs(ref.item()) < 2e-3 and dist < 2e-3 + 1e-4
