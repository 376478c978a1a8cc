"""The contact test (cover depth of each conjugate root) against a dense brute force: the
whole FS outline (tests/brute_force.py, rim included) as a shapely polygon per pose bin, the
root point placed at every motion parameter 2e-5 rad apart over the lobe, exact segment
distances."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from brute_force import fs_polygon, tooth_polygon_s1
from designs import corner_designs
from gearcad.core.conjugate import COVER_TOL, max_depth, solve_roots
from gearcad.core.kinematics import make_kinematics
from gearcad.core.profile import ToothProfile

BIN = 0.01       # rad of phi: the rim moves by nanometres within a bin


def brute_cover_depths(kin, profile, points, dt=2e-5, h=2e-3):
    """Largest signed depth of S2 ``points`` (P, 2) inside the FS over the lobe, mm."""
    lo, hi = kin.lobe
    t = np.arange(lo, hi, dt)
    pose = kin.pose(t, increasing=True)
    q = pose.to_tooth(np.asarray(points, float))                 # (P, T, 2)
    half = np.pi * profile.module
    box = (np.abs(q[..., 0]) < half) & (q[..., 1] > profile.y_root - 0.05) \
        & (q[..., 1] < profile.y_tip + 0.02)
    bins = np.round(pose.phi / BIN).astype(int)
    best = np.full(len(points), -np.inf)
    # well above the root line (20 um) the rim is farther than any depth that matters here:
    # the tooth polygon alone, one for all poses; nearer the root, the FS polygon of the bin
    high = q[..., 1] > profile.y_root + 0.02
    tooth = tooth_polygon_s1(profile, h)
    groups = [(Polygon(tooth), tooth, box & high)]
    for b in np.unique(bins[(box & ~high).any(axis=0)]):
        poly, p0 = fs_polygon(kin, profile, b * BIN)
        ring = p0.to_tooth(np.asarray(poly.exterior.coords))[:, 0, :]
        groups.append((Polygon(ring), ring, box & ~high & (bins == b)[None, :]))
    for s1, ring, use in groups:
        tree = cKDTree(ring)
        for i in range(len(points)):
            pts = q[i][use[i]]
            if not len(pts):
                continue
            inside = shapely.contains_xy(s1, pts[:, 0], pts[:, 1])
            dk, _ = tree.query(pts)
            if inside.any():
                sel = inside & (dk >= dk[inside].max() - h)
                v = float(shapely.distance(shapely.points(pts[sel]), s1.exterior).max())
            else:
                sel = dk <= dk.min() + h
                v = -float(shapely.distance(shapely.points(pts[sel]), s1.exterior).min())
            best[i] = max(best[i], v)
    return best


DESIGNS = [corner_designs()[i] for i in (0, 1, 6)]


@pytest.mark.parametrize("design", DESIGNS, ids=[d.name for d in DESIGNS])
def test_cover_depth_matches_dense_brute_force(design):
    profile = ToothProfile.from_design(design)
    kin = make_kinematics(design, "exact")
    roots = solve_roots(design, profile, profile.samples(201), kin=kin)
    depth, _ = max_depth(kin, profile, roots.xy)
    rng = np.random.default_rng(1)
    # the roots near the cover boundary, and a random sample of the rest
    near = np.flatnonzero(np.abs(depth) < 3e-3)
    pick = np.unique(np.concatenate([rng.choice(near, min(14, near.size), replace=False),
                                     rng.choice(len(roots), 6, replace=False)]))
    brute = brute_cover_depths(kin, profile, roots.xy[pick])
    # the sample holds covered roots and contact roots (depth zero at their own pose)
    assert (brute > 1e-4).any() and (np.abs(brute) < 1e-6).any()
    for i, b in zip(pick, brute):
        if b > 1e-4:                       # every cover deeper than 0.1 um is found
            assert depth[i] > COVER_TOL, (i, depth[i], b)
        if -5e-3 < b < 1e-2:               # the true depth to 0.05 um below 10 um
            assert depth[i] == pytest.approx(b, abs=5e-5), (i, depth[i], b)
