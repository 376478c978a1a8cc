"""Independent brute-force meshing clearance (shared by the tests and the stability benchmark).

Dense placement of the whole FS outline, rim included, against every CS tooth space it can
reach: FS teeth ``i - 1, i, i + 1`` as dense polygons (the concave arc continued well below the
root line) united with the rim band, the rim sampled as the deformed neutral curve offset by
``ds`` along its normal (normal from finite differences of the curve in the WG frame, rotated
into the CS frame at the same instant); the CS as a dense polygon of spaces ``-2 .. 2``. The
clearance of a side of tooth ``i`` is the smallest signed distance (shapely, exact segment
distances) of its boundary points to the CS, or minus the deepest point of either outline
inside the other, over the side's span (from the tooth axis to the rim point midway to the
neighbouring tooth). Shares no code with ``gearcad.checks.clearance`` or
``gearcad.core.rim``; it uses the design's kinematics for the tooth poses, the profile and CS
primitives only to sample them.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

H = 2e-3  # mm: sample spacing of the outlines (2 um); the segment distances are exact


def sample(prim, h=H):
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


def tooth_polygon_s1(profile, h=H, below=0.06):
    """The FS tooth in S1, the concave arcs continued to ``below`` mm under the root line and
    closed there (the rim band covers the rest)."""
    th = profile.tooth
    conv, bc, conc = profile.flank_chain()
    ox, oy = profile.Of
    y_end = profile.y_root - below
    t_end = math.asin(min(1.0, (oy - y_end) / th.rho_f))
    t = np.linspace(th.delta_L, t_end, max(2, int(math.ceil((t_end - th.delta_L) * th.rho_f / h))))
    ext = np.column_stack([ox - th.rho_f * np.cos(t), oy - th.rho_f * np.sin(t)])
    right = np.vstack([sample(conv, h), sample(bc, h)[1:], ext[1:]])
    left = right[::-1] * [-1.0, 1.0]
    # every edge sampled (the k-d prefilters measure to the vertices): tip line and bottom
    n_tip = max(2, int(math.ceil(2 * profile.A[0] / h)) + 1)
    tip = np.column_stack([np.linspace(-profile.A[0], profile.A[0], n_tip)[1:-1],
                           np.full(n_tip - 2, profile.y_tip)])
    n_bot = max(2, int(math.ceil(2 * ext[-1, 0] / h)) + 1)
    bottom = np.column_stack([np.linspace(ext[-1, 0], -ext[-1, 0], n_bot)[1:-1],
                              np.full(n_bot - 2, ext[-1, 1])])
    return np.vstack([left, tip, right, bottom])


def _rot(p, a):
    c, s = math.cos(a), math.sin(a)
    return np.column_stack([p[:, 0] * c + p[:, 1] * s, -p[:, 0] * s + p[:, 1] * c])


def rim_s2(kin, phi_tooth, u, ds):
    """Rim points (offset neutral curve) at undeformed positions ``u``, in S2 of the instant of
    the tooth at ``phi_tooth``; also the neutral points themselves."""
    d = kin.design
    g = kin.phi1_of_phi(np.asarray(u, float))
    model = kin.model
    eps = 1e-6
    def r(gg):
        rho = model.rho(gg)
        return np.column_stack([rho * np.sin(gg), rho * np.cos(gg)])
    p = r(g)
    tan = (r(g + eps) - r(g - eps)) / (2 * eps)
    tan /= np.hypot(tan[:, 0], tan[:, 1])[:, None]
    nor = np.column_stack([-tan[:, 1], tan[:, 0]])          # outward (polar angle clockwise)
    flip = np.sum(nor * p, axis=1) < 0
    nor[flip] *= -1
    phi2 = d.z1 / d.z2 * phi_tooth
    return _rot(p + ds * nor, -phi2), _rot(p, -phi2)


def fs_polygon(kin, profile, phi, h=H):
    """The FS material around tooth ``i`` at ``phi`` in S2: teeth i-1, i, i+1 and the rim."""
    d = kin.design
    pitch = 2 * math.pi / d.z1
    tooth = tooth_polygon_s1(profile, h)
    polys = []
    for k in (-1, 0, 1):
        u = phi + k * pitch
        p = kin.pose_at_phi(np.array([u]))
        placed = p.place(tooth)[:, 0, :]
        polys.append(Polygon(_rot(placed, d.z1 / d.z2 * (u - phi))))
    # rim band: offset curve, then the neutral curve offset inward, over 2.5 pitches
    arc_len = 2.5 * pitch * d.r_m
    n = int(math.ceil(arc_len / h))
    u = phi + np.linspace(-1.25 * pitch, 1.25 * pitch, n)
    outer, neutral = rim_s2(kin, phi, u, profile.tooth.ds)
    inner = neutral - 0.3 * (outer - neutral) / profile.tooth.ds
    band = Polygon(np.vstack([outer, inner[::-1]]))
    return shapely.union_all(polys + [band]), kin.pose_at_phi(np.array([phi]))


def cs_polygon(cs, h=H, spaces=2):
    pitch = cs.tooth_space_angle
    one = np.vstack([sample(p, h)[:-1] for p in cs.space_chain()])
    parts = [_rot(one, k * pitch) for k in range(-spaces, spaces + 1)]
    line = np.vstack(parts)
    R = cs.root_radius + 1.0
    g = np.linspace(math.atan2(*line[-1]), math.atan2(*line[0]), 200)
    return Polygon(np.vstack([line, np.column_stack([R * np.sin(g), R * np.cos(g)])]))


def _to_s1(pose, pts):
    return pose.to_tooth(pts)[:, 0, :]


def _signed_min(points, other_poly, other_tree, h):
    """(smallest signed distance of ``points`` to ``other_poly``: negative inside) exactly,
    with a k-d tree prefilter on the polygon's vertices."""
    inside = shapely.contains_xy(other_poly, points[:, 0], points[:, 1])
    dk, _ = other_tree.query(points)
    bnd = other_poly.exterior
    if inside.any():
        sel = inside & (dk >= dk[inside].max() - h)
        d = shapely.distance(shapely.points(points[sel]), bnd)
        return -float(d.max())
    sel = dk <= dk.min() + h
    d = shapely.distance(shapely.points(points[sel]), bnd)
    return float(d.min())


def side_clearances(kin, profile, cs, phi, h=H, cs_poly=None):
    """(right, left) brute-force signed clearance of tooth ``i`` at undeformed ``phi``, mm."""
    fs, pose = fs_polygon(kin, profile, phi, h)
    cs_poly = cs_poly if cs_poly is not None else cs_polygon(cs, h)
    fs_b = np.asarray(fs.exterior.coords)
    cs_b = np.asarray(cs_poly.exterior.coords)
    # the side spans: from the tooth axis to the rim point midway to the neighbouring tooth
    pitch = 2 * math.pi / kin.design.z1
    ends, _ = rim_s2(kin, phi, np.array([phi - pitch / 2, phi + pitch / 2]), profile.tooth.ds)
    x_end = _to_s1(pose, ends)[:, 0]
    fs1, cs1 = _to_s1(pose, fs_b), _to_s1(pose, cs_b)
    tree_cs, tree_fs = cKDTree(cs_b), cKDTree(fs_b)
    out = []
    for lo, hi in ((0.0, x_end[1]), (x_end[0], 0.0)):
        f = (fs1[:, 0] >= lo) & (fs1[:, 0] <= hi)
        c = (cs1[:, 0] >= lo) & (cs1[:, 0] <= hi)
        a = _signed_min(fs_b[f], cs_poly, tree_cs, h)
        cs_pts = cs_b[c]
        inside = shapely.contains_xy(fs, cs_pts[:, 0], cs_pts[:, 1])
        if inside.any():
            dk, _ = tree_fs.query(cs_pts[inside])
            sel = dk >= dk.max() - h
            b = -float(shapely.distance(shapely.points(cs_pts[inside][sel]), fs.exterior).max())
            a = min(a, b)
        out.append(a)
    return out[0], out[1]


def side_points_s1(kin, profile, phi, h=H, left=False):
    """Dense points of one side of the FS tooth at undeformed ``phi`` in its S1: the half tooth
    (concave arc continued under the root line) and the rim (the offset neutral curve,
    :func:`rim_s2`) from the tooth axis to the point midway to the neighbouring tooth. Points
    inside the material may be among them: they are never nearer the CS than the outline."""
    pitch = 2 * math.pi / kin.design.z1
    tooth = tooth_polygon_s1(profile, h)
    half = tooth[tooth[:, 0] <= 0] if left else tooth[tooth[:, 0] >= 0]
    pose = kin.pose_at_phi(np.array([phi]))
    n = int(math.ceil(pitch / 2 * kin.design.r_m / h)) + 1
    u = phi + (np.linspace(-pitch / 2, 0.0, n) if left else np.linspace(0.0, pitch / 2, n))
    rim, _ = rim_s2(kin, phi, u, profile.tooth.ds)
    rim1 = _to_s1(pose, rim)
    # the rim under the half tooth lies inside the continued flank: keep what is outside it
    return np.vstack([half, rim1])
