"""The exact 2D clearance engine and the backlash (docs/theory.md section 6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from brute_force import sample, side_points_s1
import pytest
from scipy.spatial import cKDTree

from gearcad.checks.clearance import ClearanceEngine, RegionSDF, sweep, tooth_phi
from gearcad.core.geometry2d import Arc, Line, rotate_chain
from gearcad.core.kinematics import make_kinematics


# ---------------------------------------------------------------------------------------------
# independent brute force: dense point samples of both outlines (spacing h), a k-d tree for the
# nearest distance, the CS flank as a polar graph for the side and for the circumferential
# backlash (the polar-angle gap along each FS point's circle). Shares no code with
# gearcad.clearance beyond the geometry objects it samples.


def fs_side_s1(profile, h, left=False):
    """The side with a straight root line from D (for placing a tooth by hand, where the rim
    does not matter)."""
    x_half = math.pi * profile.module / 2
    pts = [sample(Line((0.0, profile.y_tip), profile.A), h)]
    pts += [sample(p, h) for p in profile.flank_chain()]
    D = np.asarray(profile.D)
    n = int(math.ceil((x_half - D[0]) / h)) + 1
    pts.append(np.column_stack([np.linspace(D[0], x_half, n), np.full(n, profile.y_root)]))
    p = np.vstack(pts)
    if left:
        p = p * [-1.0, 1.0]
    return p


def cs_right_boundary(cs, h):
    """Space 0: root circle (whole space), right flank, tip circle to space 1: dense, S2."""
    chain = cs.space_chain()
    n = len(cs.flank_chain())
    pieces = chain[n:]          # root arc, right flank, tip arc
    return np.vstack([sample(p, h) for p in pieces])


def place(pose_k, pts1):
    """S1 -> S2 for one pose (scalars psi, o2)."""
    c, s = math.cos(pose_k[0]), math.sin(pose_k[0])
    x = pts1[:, 0] * c + pts1[:, 1] * s + pose_k[1]
    y = -pts1[:, 0] * s + pts1[:, 1] * c + pose_k[2]
    return np.column_stack([x, y])


def clearance_and_backlash(kin, profile, cs, phi, pose_k, r_p1, left=False, h=1e-5):
    """(normal clearance, circumferential backlash), mm, of one side of the tooth at undeformed
    ``phi`` (pose ``pose_k = (psi, o2x, o2y)``), the rim included (``side_points_s1``).
    The comparison is made on the right-hand geometry: the left side and the CS left flank
    are mirrored."""
    fs = place(pose_k, side_points_s1(kin, profile, phi, h, left))
    cs_pts = cs_right_boundary(cs, h)
    if left:
        cs_pts = cs_pts * [-1.0, 1.0]
    cmp = fs * [-1.0, 1.0] if left else fs          # compare on the right-hand geometry
    ref = cs_pts * [-1.0, 1.0] if left else cs_pts
    # the CS right flank is a polar graph g = g_cs(r) between the tip and root circles; the
    # material lies at larger polar angle (clockwise from y2) and beyond the root circle
    r_cs = np.hypot(*ref.T)
    g_cs = np.arctan2(ref[:, 0], ref[:, 1])
    flank = (r_cs <= cs.root_radius - 1e-9) & (r_cs >= cs.tip_radius + 1e-9)
    order = np.argsort(r_cs[flank])
    rr, gg = r_cs[flank][order], g_cs[flank][order]
    r_p = np.hypot(*cmp.T)
    g_p = np.arctan2(cmp[:, 0], cmp[:, 1])
    inside = (r_p > cs.root_radius) | ((r_p >= cs.tip_radius)
                                       & (g_p > np.interp(r_p, rr, gg)))
    # nearest distances: a coarse pass (every 100th CS point) picks the FS points that can hold
    # the extreme; the fine cloud is queried for those only (bound: the coarse spacing)
    coarse = cs_pts[::100]
    hc = 100 * h
    dc, _ = cKDTree(coarse).query(fs)
    if inside.any():
        sel = inside & (dc >= dc[inside].max() - 2 * hc)
    else:
        sel = dc <= dc.min() + 2 * hc
    # exact distances to the CS polyline, to the two segments at the nearest vertex (not to
    # the vertex: at a near-contact it would be off by up to h^2 / (8 d))
    q = fs[sel]
    _, k = cKDTree(cs_pts).query(q)
    dist = np.full(len(q), np.inf)
    for j in (k - 1, k):
        j = np.clip(j, 0, len(cs_pts) - 2)
        a_, b_ = cs_pts[j], cs_pts[j + 1]
        d = b_ - a_
        L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
        u = np.clip(np.einsum("ij,ij->i", q - a_, d) / L2, 0.0, 1.0)
        dist = np.minimum(dist, np.hypot(*(q - a_ - u[:, None] * d).T))
    clearance = -dist.max() if inside.any() else dist.min()
    m = (r_p >= rr[0]) & (r_p <= rr[-1])
    gap = np.interp(r_p[m], rr, gg) - g_p[m]
    return clearance, gap.min() * r_p1 if m.any() else math.nan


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
    """Against dense sampling of both outlines (10 nm), rim included, a k-d tree and the
    polar-angle gap: to 3 nm, both flanks, normal clearance and circumferential backlash."""
    d, a = reference_design, exact_analysis
    phi = 2 * math.pi * np.arange(10) / d.z1
    bl = engine.backlash(phi)
    pose = engine.poses(phi)
    for i in range(10):
        pk = (pose.psi[i], pose.o2[0, i], pose.o2[1, i])
        for side, left in (("right", False), ("left", True)):
            c, b = clearance_and_backlash(engine.kin, a.profile, a.cs, float(phi[i]), pk,
                                          d.r_p1, left=left, h=1e-5)
            assert bl[f"clearance_{side}"][i] == pytest.approx(c, abs=3e-6), (i, side)
            assert bl[f"backlash_{side}"][i] == pytest.approx(b, abs=3e-6), (i, side)
    # the published reference design (docs/reference-design.md): the working (right) flank within about +-1 um, the opposite flank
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
