"""Independent brute-force evaluation of clearance and backlash for the check tests.

Dense point samples of both outlines (spacing ``h``), a k-d tree for the nearest distance, a
point-in-polygon test for the side, and the polar-angle gap for the circumferential backlash.
It shares no code with gearcad.clearance beyond the geometry objects it samples.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree


def sample(prim, h):
    """Points along an Arc or Line every ``h`` mm (both ends included)."""
    if prim.kind == "line":
        n = max(2, int(math.ceil(prim.length / h)) + 1)
        t = np.linspace(0, 1, n)[:, None]
        return (1 - t) * np.asarray(prim.start) + t * np.asarray(prim.end)
    c = np.asarray(prim.center)
    a0 = math.atan2(prim.start[1] - c[1], prim.start[0] - c[0])
    da = prim.sweep
    n = max(2, int(math.ceil(abs(da) * prim.radius / h)) + 1)
    a = a0 + np.linspace(0, da, n)
    return c + prim.radius * np.column_stack([np.cos(a), np.sin(a)])


def fs_side_s1(profile, h, left=False):
    x_half = math.pi * profile.module / 2
    pts = [sample(type("L", (), {"kind": "line", "length": profile.A[0],
                                  "start": (0.0, profile.y_tip), "end": profile.A})(), h)]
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


def clearance_and_backlash(profile, cs, pose_k, r_p1, left=False, h=1e-5):
    """(normal clearance, circumferential backlash), mm, of one side at one pose.

    ``pose_k = (psi, o2x, o2y)``. The left side is evaluated directly: the FS left side and
    the CS left flank are the mirror images of the right ones."""
    fs = place(pose_k, fs_side_s1(profile, h, left))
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
    dist, _ = cKDTree(cs_pts).query(fs[sel])
    clearance = -dist.max() if inside.any() else dist.min()
    m = (r_p >= rr[0]) & (r_p <= rr[-1])
    gap = np.interp(r_p[m], rr, gg) - g_p[m]
    return clearance, gap.min() * r_p1 if m.any() else math.nan
