"""Conjugate solve against independent data, theory agreement, true contact, symmetry and the
published circles of the reference design."""

from dataclasses import replace

import numpy as np
import pytest

from conftest import load_reference_points
from gearcad.core.analysis import analyze, distance_to_circle
from gearcad.core.conjugate import solve_roots
from gearcad.core.kinematics import make_kinematics
from gearcad.core.meshing_equation import envelope_equation, kinematic_equation
from gearcad.core.profile import SEGMENTS, ToothProfile

PUBLISHED = {  # the published reference design (docs/reference-design.md): (centre, radius) of the least-squares CS arcs
    "exact": {"convex": ((0.6747, 25.7926), 0.4990), "concave": ((-0.4367, 25.6047), 0.6273)},
    "approximate": {"convex": ((0.6834, 25.7988), 0.5087),
                    "concave": ((-0.4316, 25.6067), 0.6219)},
}


@pytest.fixture(scope="module")
def profile(reference_design):
    return ToothProfile.from_design(reference_design)


@pytest.mark.parametrize("principle", ["exact", "approximate"])
def test_roots_match_independent_points(reference_design, profile, principle):
    ref = load_reference_points(principle)
    s = np.unique(ref["s"])
    r = solve_roots(reference_design, profile, s, principle)
    assert len(r) == len(ref)  # two roots ("dual conjugate") at every sample
    key = {(round(float(a), 9), int(b)): (c, x, y, seg) for a, b, c, x, y, seg in
           zip(ref["s"], ref["branch"], ref["phi1"], ref["x"], ref["y"], ref["segment"])}
    for i in range(len(r)):
        phi1, x, y, seg = key[(round(float(r.s[i]), 9), int(r.branch[i]))]
        assert SEGMENTS[r.segment[i]] == seg
        assert abs(r.phi1[i] - phi1) < 5e-9
        assert np.hypot(r.xy[i, 0] - x, r.xy[i, 1] - y) < 5e-9  # CSV rounded to 1 nm


@pytest.mark.parametrize("principle", ["exact", "approximate"])
def test_contact_flags_match_independent_points(reference_design, profile, principle):
    """The flags agree one for one. At one region boundary a point the independent data call
    contact is covered by 0.98 um (confirmed by a brute-force polygon test during
    development): below COVER_TOL, so contact here too, with its cover depth reported."""
    from gearcad.core.conjugate import COVER_TOL, max_depth

    ref = load_reference_points(principle)
    r = solve_roots(reference_design, profile, np.unique(ref["s"]), principle)
    depth, _ = max_depth(make_kinematics(reference_design, principle), profile, r.xy)
    flag = {(round(float(a), 9), int(b)): bool(c) for a, b, c in
            zip(ref["s"], ref["branch"], ref["contact"])}
    ours = depth <= COVER_TOL
    theirs = np.array([flag[(round(float(r.s[i]), 9), int(r.branch[i]))] for i in range(len(r))])
    assert np.array_equal(ours, theirs)
    # the classification is not marginal: covered roots are covered by 15 um or more
    assert depth[~ours].min() > 10e-6 and depth[ours].max() < COVER_TOL


@pytest.mark.parametrize("principle", ["exact", "approximate"])
def test_envelope_and_kinematic_agree(reference_design, profile, principle):
    s = profile.samples(401)
    a = solve_roots(reference_design, profile, s, principle, "envelope")
    b = solve_roots(reference_design, profile, s, principle, "kinematic")
    assert len(a) == len(b)
    assert np.max(np.abs(a.t - b.t)) < 1e-9
    # the two forms are computed differently but agree to rounding away from the roots
    kin = make_kinematics(reference_design, principle)
    r1, t1, n1, _, _ = profile.evaluate(s[::20])
    pose = kin.pose(np.linspace(-1.4, 1.4, 57))
    args = (pose.psi, pose.psi_t, pose.o2_t[0], pose.o2_t[1])
    e = envelope_equation(r1[:, :1], r1[:, 1:], t1[:, :1], t1[:, 1:], *args)
    k = kinematic_equation(r1[:, :1], r1[:, 1:], n1[:, :1], n1[:, 1:], *args)
    assert np.max(np.abs(e - k)) < 1e-12 * np.max(np.abs(e))


@pytest.mark.parametrize("principle", ["exact", "approximate"])
def test_each_root_is_a_true_contact(reference_design, profile, principle):
    """Independent of the meshing code: at t* the FS point moves along the FS tangent
    (finite differences of the placed point), and the conjugate curve's tangent (from
    neighbouring conjugate points) is perpendicular to the FS normal there."""
    kin = make_kinematics(reference_design, principle)
    s = profile.samples(2001)
    r = solve_roots(reference_design, profile, s, principle, kin=kin)
    r1, _, n1, _, _ = profile.evaluate(r.s)
    h = 1e-5
    idx = np.arange(0, len(r), 25)
    p_plus = np.array([kin.pose(np.array([r.t[i] + h])).place(r1[i:i + 1])[0, 0] for i in idx])
    p_minus = np.array([kin.pose(np.array([r.t[i] - h])).place(r1[i:i + 1])[0, 0] for i in idx])
    vel = (p_plus - p_minus) / (2 * h)
    n2 = r.normal[idx]
    speed = np.hypot(*vel.T)
    assert np.all(np.abs(np.sum(vel * n2, axis=1)) < 1e-6 * speed)
    # the point itself is the placed FS point
    placed = np.array([kin.pose(np.array([r.t[i]])).place(r1[i:i + 1])[0, 0] for i in idx])
    assert np.max(np.hypot(*(placed - r.xy[idx]).T)) < 1e-12
    # conjugate curve tangent is perpendicular to the common normal (same branch, same piece)
    for br in (1, 2):
        for seg in (0, 1, 2):
            m = np.flatnonzero((r.branch == br) & (r.segment == seg))
            if m.size < 5:
                continue
            m = m[np.argsort(r.s[m])]
            tang = np.gradient(r.xy[m], r.s[m], axis=0)
            tang /= np.hypot(*tang.T)[:, None]
            cos = np.abs(np.sum(tang[2:-2] * r.normal[m][2:-2], axis=1))
            assert np.max(cos) < 1e-3, (br, seg)


def test_left_flank_is_the_mirror_image(reference_design, profile):
    s = profile.samples(301)
    right = solve_roots(reference_design, profile, s, "exact", flank="right")
    left = solve_roots(reference_design, profile, s, "exact", flank="left")
    assert len(left) == len(right)
    assert np.array_equal(left.branch, right.branch)
    assert np.max(np.abs(left.t + right.t)) < 1e-12
    assert np.max(np.abs(left.xy * [-1, 1] - right.xy)) < 1e-11


@pytest.mark.parametrize("principle,concave_tol,convex_tol",
                         [("exact", 0.5e-3, 3e-3), ("approximate", 1e-3, 3e-3)])
def test_published_circles(request, principle, concave_tol, convex_tol):
    a = request.getfixturevalue(f"{principle}_analysis")
    r, cs = a.roots, a.cs
    for part, fit, mask in (("concave", cs.concave, (r.branch == 1) & (r.segment == 0)),
                            ("convex", cs.convex, r.branch == 2)):
        centre, radius = PUBLISHED[principle][part]
        tol = concave_tol if part == "concave" else convex_tol
        pts = r.xy[mask & a.contact]
        assert len(pts) > 100
        assert np.max(np.abs(distance_to_circle(pts, centre, radius))) < tol, part
        # the fitted arc over the points' working span
        ang = np.arctan2(pts[:, 1] - fit.center[1], pts[:, 0] - fit.center[0])
        g = np.linspace(ang.min(), ang.max(), 400)
        arc = np.column_stack([fit.center[0] + fit.radius * np.cos(g),
                               fit.center[1] + fit.radius * np.sin(g)])
        assert np.max(np.abs(distance_to_circle(arc, centre, radius))) < tol, part
    if principle != "exact":
        return
    # working spans of reference-design.md (exact principle)
    cc = r.xy[(r.branch == 1) & (r.segment == 0) & a.contact]
    cv = r.xy[(r.branch == 2) & a.contact]
    assert cc[:, 1].min() == pytest.approx(25.73, abs=0.01)
    assert cc[:, 1].max() == pytest.approx(25.91, abs=0.01)
    assert cv[:, 1].min() == pytest.approx(25.56, abs=0.01)
    assert cv[:, 1].max() == pytest.approx(25.70, abs=0.04)


def test_regions_of_the_reference(exact_analysis):
    reg = {(g["branch"], g["segment"]): g for g in exact_analysis.regions()}
    c1 = reg[(1, "convex")]
    assert c1["phi1_min"] == pytest.approx(0.050, abs=1e-3)
    assert 0.150 < c1["phi1_max"] < 0.156
    # region 2 gives contact only on the convex arc
    assert reg[(2, "tangent")]["n_contact"] == 0 and reg[(2, "concave")]["n_contact"] == 0
    assert reg[(2, "convex")]["n_contact"] > 0
    # region 1 runs through all three pieces, only the upper part of the concave arc touches
    cc = reg[(1, "concave")]
    assert 0 < cc["n_contact"] < cc["n_roots"] / 4
    assert cc["contact_s_min"] == pytest.approx(exact_analysis.profile.l2, abs=1e-3)


def test_fitted_flank_stays_on_the_exact_conjugate(exact_analysis, approximate_analysis):
    for a in (exact_analysis, approximate_analysis):
        cs = a.cs
        dev = np.min([p.distance(cs.exact_points) for p in cs.flank_chain()], axis=0)
        assert dev.max() < 0.5e-3
        assert cs.tip_radius == pytest.approx(25.56, abs=0.01)  # reference-design.md
        assert cs.root_radius > cs.fs_tip_path_radius
        assert cs.fs_tip_path_radius == pytest.approx(a.design.r_m + a.design.w0 + 0.9,
                                                      abs=1e-3)


def test_too_little_deformation_has_no_conjugate(reference_design):
    """With half the deformation this tooth form has no envelope at all: a clean SolveError."""
    from gearcad.core.errors import SolveError

    with pytest.raises(SolveError, match="fewer than 3 contact points"):
        analyze(replace(reference_design, w0=reference_design.w0 / 2), "exact", "envelope", 121)


def test_other_models_and_lobes(reference_design):
    for d in (replace(reference_design, model="ellipse"),
              replace(reference_design, lobes=4, z2=164, w0=0.3175)):
        a = analyze(d, "exact", "envelope", 201)
        assert a.contact.any()
        assert a.cs.concave.max_deviation < 5e-3


def test_random_designs_fail_only_cleanly(reference_design):
    """Stability run: seeded random variations of the reference; each either analyses or ends
    in a GearcadError (never another exception)."""
    from gearcad.core.design import derive_g1_offsets
    from gearcad.core.errors import GearcadError

    rng = np.random.default_rng(7)
    ok = 0
    for _ in range(12):
        t = reference_design.tooth
        t = replace(t, rho_a=t.rho_a * rng.uniform(0.9, 1.1), la=t.la * rng.uniform(0.97, 1.03),
                    ha=t.ha * rng.uniform(0.9, 1.1))
        t = derive_g1_offsets(reference_design.module, t)
        d = replace(reference_design, tooth=t, w0=reference_design.w0 * rng.uniform(0.9, 1.1),
                    z1=int(rng.choice([100, 160, 200])))
        d = replace(d, z2=d.z1 + 2)
        try:
            a = analyze(d, "exact", "envelope", 121)
            ok += 1
            assert a.cs.concave.radius > 0
        except GearcadError:
            pass
    assert ok >= 6


def test_design_without_region_two_contact(reference_design):
    """With 10 % more deformation region 2 never touches; the CS convex flank is then the
    region-1 conjugate of the FS concave arc, and the fitted flank still follows the exact
    conjugate closely."""
    a = analyze(replace(reference_design, w0=reference_design.w0 * 1.1), "exact", "envelope",
                401)
    assert not (a.contact & (a.roots.branch == 2)).any()
    assert a.cs.convex is not None
    assert a.cs.flank_deviation < 0.1e-3
    assert a.cs.tip_radius > a.cs.fs_root_path_radius
