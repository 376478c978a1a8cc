"""The contact test's fast paths against the exhaustive search, over the 16 designs of the
brute-force checks and 20 seeded ones: the compiled kernel and the numpy formulation agree on
every cover depth to 1 nm and on every contact flag; deciding first never flips a flag, and
the lower bounds it keeps stay below the exact depths; the Lipschitz and second-order bounds
the search prunes with are never below the depths they bound (dense samples inside random
cells)."""

from __future__ import annotations

import numpy as np
import pytest

from designs import corner_designs, random_designs
from gearcad.core import conjugate as C
from gearcad.core import kernels
from gearcad.core.kinematics import make_kinematics
from gearcad.core.profile import ToothProfile
from gearcad.core.rim import rim_arcs

NM = 1e-6                       # mm
DESIGNS = corner_designs() + random_designs(4, seed=21) + random_designs(20, seed=5)
SAMPLES = 101                   # profile samples per design (about 200 roots)
HAVE_COMPILED = kernels.compiled() is not None


def _roots(design):
    profile = ToothProfile.from_design(design)
    kin = make_kinematics(design, "exact")
    roots = C.solve_roots(design, profile, profile.samples(SAMPLES), kin=kin)
    return kin, profile, roots.xy


@pytest.fixture(scope="module")
def cases():
    out = []
    for d in DESIGNS:
        kin, profile, pts = _roots(d)
        ref, _ = C.max_depth(kin, profile, pts, fast=False)
        out.append((d.name, kin, profile, pts, ref))
    return out


def _check(name, ref, depth, exact, covered):
    flags = ref > C.COVER_TOL
    assert np.array_equal(covered, flags), (name, np.flatnonzero(covered != flags))
    assert np.abs(depth[exact] - ref[exact]).max() < NM, name
    # a point decided by its first cover keeps a lower bound above the tolerance
    assert (depth[~exact] > C.COVER_TOL).all(), name
    assert (depth[~exact] <= ref[~exact] + NM).all(), name


def test_numpy_path_equals_the_exhaustive_search(cases):
    for name, kin, profile, pts, ref in cases:
        depth, _ = C.max_depth(kin, profile, pts, compiled=False)
        _check(name, ref, depth, np.ones(len(pts), bool), depth > C.COVER_TOL)
        t = C.contact_test(kin, profile, pts, compiled=False)
        _check(name, ref, t.bound, t.exact, t.covered)


@pytest.mark.skipif(not HAVE_COMPILED, reason="numba is not installed")
def test_compiled_kernel_equals_the_exhaustive_search_and_the_numpy_path(cases):
    decided = 0
    for name, kin, profile, pts, ref in cases:
        depth, _ = C.max_depth(kin, profile, pts, compiled=True)
        _check(name, ref, depth, np.ones(len(pts), bool), depth > C.COVER_TOL)
        pure, _ = C.max_depth(kin, profile, pts, compiled=False)
        assert np.abs(depth - pure).max() < NM, name
        t = C.contact_test(kin, profile, pts, compiled=True)
        _check(name, ref, t.bound, t.exact, t.covered)
        decided += int((~t.exact).sum())
        assert np.abs(t.depth() - ref).max() < NM, name
    assert decided > 0          # the scan decides covered points without refinement


def _cell_setup(design):
    kin, profile, pts = _roots(design)
    grid = C._scan_grid(kin, 720)
    pose = kin.pose(grid)
    rr = rim_arcs(kin, profile, pose.phi, ahead=True)
    rl = rim_arcs(kin, profile, pose.phi, ahead=False)
    hp = np.stack([grid, pose.psi, pose.psi_t, pose.o2[0], pose.o2[1], pose.o2_t[0],
                   pose.o2_t[1]])
    cs = np.stack([np.cos(pose.psi), np.sin(pose.psi)])
    return (kin, profile, pts, pose, hp, cs, kernels.outline_params(profile),
            kernels.rim_table(profile, rr, rl), kernels.rim_table(profile, rr, rl, mid=True))


@pytest.mark.parametrize("design", [DESIGNS[i] for i in (0, 6, 10, 14, 20)],
                         ids=lambda d: d.name)
def test_bounds_are_never_below_the_depth(design):
    """On random cells near each root's deepest poses: the slope of the depth between dense
    samples never exceeds the Lipschitz bound ``|psi_t| |p - o2| + |o2_t|`` of the cell (away
    from the edge of the span, where the depth jumps), and the largest sampled depth never
    exceeds the second-order bound where that applies."""
    kin, profile, pts, pose, hp, cs, prm, rt, rmid = _cell_setup(design)
    rng = np.random.default_rng(3)
    n_lip = n_second = 0
    for i in rng.choice(len(pts), 12, replace=False):
        px, py = pts[i]
        q = pose.to_tooth(pts[i:i + 1])[0]
        d = np.array([kernels.cell_distance(prm, q[k, 0], q[k, 1], rt, 0 if q[k, 0] >= 0 else 12,
                                            k) for k in range(len(q))])
        near = np.argsort(-d)[:40]
        for c in rng.choice(np.minimum(near, len(q) - 2), 6):
            t = np.linspace(hp[0, c], hp[0, c + 1], 257)
            f = np.array([kernels._depth_in_cell(prm, hp, rmid, c, px, py, tt) for tt in t])
            lever = np.hypot(px - hp[3, c:c + 2], py - hp[4, c:c + 2])
            lip = (np.abs(hp[2, c:c + 2]) * lever + np.hypot(hp[5, c:c + 2], hp[6, c:c + 2])).max()
            gap = [kernels._scan_value(prm, hp, cs, rt, px, py, k, np.inf)[2] for k in (c, c + 1)]
            if kernels._half(gap[0], gap[1], lip * (t[-1] - t[0])) == 0.5:
                slope = np.abs(np.diff(f) / np.diff(t)).max()
                assert slope <= lip * 1.05, (design.name, i, c, slope, lip)
                assert f.max() <= max(d[c], d[c + 1]) + lip * 1.05 * (t[-1] - t[0]) / 2
                n_lip += 1
            mb = kernels._cell_motion_bounds(hp, c)
            u = kernels._second_order_bound(prm, hp, cs, rt, c, c + 1, px, py, d[c], d[c + 1],
                                            *mb)
            if np.isfinite(u):
                assert f.max() <= u + 1e-9, (design.name, i, c, f.max(), u)
                n_second += 1
    assert n_lip > 20 and n_second > 5
