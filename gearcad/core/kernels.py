"""Compiled kernels of the contact test (docs/theory.md section 4, "The contact test").

The per-point signed distance to the FS tooth cell and the search for a point's deepest
penetration over the poses of one lobe, written once as scalar Python on plain floats and
arrays. With numba installed (``gearcad[fast]``) they are compiled on first use
(``cache=True``: a fresh process loads the machine code from ``__pycache__`` instead of
compiling it again); without numba, or with ``GEARCAD_PURE=1`` in the environment,
:mod:`gearcad.core.conjugate` runs its numpy formulation of the same test, which gives the same
depths to rounding and the same contact flags (tested against each other).

numba is imported here only, and only when a kernel is first asked for: importing the core
loads numpy and scipy only.

The cell outline is passed as one float array (:func:`outline_params`) and the rims of the
scan poses as a (12, M) table (:func:`rim_table`), so that the kernels take arrays and floats
only. No ``arctan2``: whether a point's nearest point on an arc lies inside the arc is decided
by the signs of two cross products with the arc's end directions (every arc of the outline
spans less than a half turn).
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

# indices into the outline array
(_AX, _AY, _YTIP, _BX, _BY, _DX, _DY, _L2, _OAX, _OAY, _RA, _CA0, _SA0, _CA1, _SA1, _OFX,
 _OFY, _RF, _CF0, _SF0, _YROOT, _CX, _CY, _SLOPE, _N) = range(25)

_STATE: dict = {}
#: the decorator of the scalar kernels: the identity here; numba's ``njit`` in the compiled
#: copy of this module (:func:`compiled` loads this file a second time with ``JIT`` set)
_jit = globals().get("JIT", lambda f: f)


def outline_params(profile) -> np.ndarray:
    """The FS tooth's outline constants as one float array (indices ``_AX`` ...)."""
    th = profile.tooth
    p = np.zeros(_N)
    p[_AX], p[_AY] = profile.A
    p[_YTIP] = profile.y_tip
    p[_BX], p[_BY] = profile.B
    p[_DX], p[_DY] = profile.C[0] - profile.B[0], profile.C[1] - profile.B[1]
    p[_L2] = p[_DX] ** 2 + p[_DY] ** 2
    p[_OAX], p[_OAY] = profile.Oa
    p[_RA] = th.rho_a
    p[_CA0], p[_SA0] = math.cos(th.delta_L), math.sin(th.delta_L)
    p[_CA1], p[_SA1] = math.cos(profile.alpha_a), math.sin(profile.alpha_a)
    p[_OFX], p[_OFY] = profile.Of
    p[_RF] = th.rho_f
    # the concave arc starts at polar angle delta_L - pi about Of
    p[_CF0], p[_SF0] = -math.cos(th.delta_L), -math.sin(th.delta_L)
    p[_YROOT] = profile.y_root
    p[_CX], p[_CY] = profile.C
    drop = profile.B[1] - profile.C[1]
    p[_SLOPE] = (profile.C[0] - profile.B[0]) / drop if drop > 0 else 0.0
    return p


def rim_table(rim_right, rim_left) -> np.ndarray:
    """Rows R, cy, E_x, E_y, M_x, M_y of the right rim, then of the left rim mirrored to
    ``x1 > 0``, per pose: (12, M)."""
    rows = []
    for r, sign in ((rim_right, 1.0), (rim_left, -1.0)):
        rows += [r.radius, r.center_y, sign * r.joint[:, 0], r.joint[:, 1], sign * r.end[:, 0],
                 r.end[:, 1]]
    return np.ascontiguousarray(np.stack(rows), dtype=float)


# ---------------------------------------------------------------------------------------------
# scalar kernels (plain Python; compiled by numba when available)


@_jit
def _arc_distance(px, py, ox, oy, r, c0, s0, c1, s1):
    """Distance of (px, py) from the arc about (ox, oy) of radius r from direction (c0, s0)
    counter-clockwise to (c1, s1), less than a half turn."""
    wx, wy = px - ox, py - oy
    if c0 * wy - s0 * wx >= 0.0 and wx * s1 - wy * c1 >= 0.0:
        return abs(math.sqrt(wx * wx + wy * wy) - r)
    ex, ey = wx - r * c0, wy - r * s0
    fx, fy = wx - r * c1, wy - r * s1
    return math.sqrt(min(ex * ex + ey * ey, fx * fx + fy * fy))


@_jit
def cell_distance(p, x, y, R, cy, ex, ey, mx, my):
    """Signed distance of the S1 point (x, y) from the outline of the FS tooth cell, positive
    inside; ``R, cy, ex, ey, mx, my``: the rim of the point's side (``x >= 0``: ahead, else
    behind, mirrored), as in :func:`gearcad.core.conjugate.cell_signed_distance`."""
    xa = abs(x)
    ax, ay, ytip = p[_AX], p[_AY], p[_YTIP]
    # half tip line (0, y_tip) -> A
    u = min(max(xa / ax, 0.0), 1.0)
    gx, gy = xa - u * ax, y - ytip - u * (ay - ytip)
    d2 = gx * gx + gy * gy
    # straight piece B -> C
    l2 = p[_L2]
    if l2 > 0.0:
        bx, by, dx, dy = p[_BX], p[_BY], p[_DX], p[_DY]
        u = min(max(((xa - bx) * dx + (y - by) * dy) / l2, 0.0), 1.0)
        gx, gy = xa - bx - u * dx, y - by - u * dy
        d2 = min(d2, gx * gx + gy * gy)
    dist = math.sqrt(d2)
    # convex arc about Oa from delta_L to alpha_a
    dist = min(dist, _arc_distance(xa, y, p[_OAX], p[_OAY], p[_RA], p[_CA0], p[_SA0], p[_CA1],
                                   p[_SA1]))
    # concave arc about Of from delta_L - pi to the joint E
    ofx, ofy, rf = p[_OFX], p[_OFY], p[_RF]
    wx, wy = ex - ofx, ey - ofy
    wn = math.sqrt(wx * wx + wy * wy)
    dist = min(dist, _arc_distance(xa, y, ofx, ofy, rf, p[_CF0], p[_SF0], wx / wn, wy / wn))
    # rim arc about (0, cy) from M to E
    vx, vy = mx, my - cy
    vn = math.sqrt(vx * vx + vy * vy)
    wx, wy = ex, ey - cy
    wn = math.sqrt(wx * wx + wy * wy)
    dist = min(dist, _arc_distance(xa, y, 0.0, cy, R, vx / vn, vy / vn, wx / wn, wy / wn))
    # inside: under the tip line and inside the flank (concave arc continued down to E), or
    # under the rim arc; within the cell's span
    yroot = p[_YROOT]
    if y >= yroot:
        yc = min(y, ytip)
        if yc >= p[_BY]:
            xf = p[_OAX] + math.sqrt(max(p[_RA] ** 2 - (yc - p[_OAY]) ** 2, 0.0))
        elif yc <= p[_CY]:
            xf = ofx - math.sqrt(max(rf * rf - (ofy - yc) ** 2, 0.0))
        else:
            xf = p[_BX] + (p[_BY] - yc) * p[_SLOPE]
    else:
        yc = min(max(y, ey), yroot)
        xf = ofx - math.sqrt(max(rf * rf - (ofy - yc) ** 2, 0.0))
    ry = y - cy
    inside = (((y <= ytip) and (y >= ey) and (xa <= xf)) or (xa * xa + ry * ry <= R * R)) \
        and xa <= mx
    return dist if inside else -dist


@_jit
def _pose_in_cell(hp, c, t):
    """psi, o2x, o2y at ``t`` inside scan cell ``c``: cubic Hermite interpolants of the scan
    poses. ``hp``: rows t, psi, psi_t, o2x, o2y, o2x_t, o2y_t of the scan poses."""
    a = hp[0, c]
    h = hp[0, c + 1] - a
    s = (t - a) / h
    s2 = s * s
    s3 = s2 * s
    w0 = 2.0 * s3 - 3.0 * s2 + 1.0
    w1 = (s3 - 2.0 * s2 + s) * h
    w2 = -2.0 * s3 + 3.0 * s2
    w3 = (s3 - s2) * h
    psi = w0 * hp[1, c] + w1 * hp[2, c] + w2 * hp[1, c + 1] + w3 * hp[2, c + 1]
    ox = w0 * hp[3, c] + w1 * hp[5, c] + w2 * hp[3, c + 1] + w3 * hp[5, c + 1]
    oy = w0 * hp[4, c] + w1 * hp[6, c] + w2 * hp[4, c + 1] + w3 * hp[6, c + 1]
    return psi, ox, oy


@_jit
def _depth_in_cell(p, hp, rims, c, px, py, t):
    psi, ox, oy = _pose_in_cell(hp, c, t)
    cs, sn = math.cos(psi), math.sin(psi)
    dx, dy = px - ox, py - oy
    x, y = dx * cs - dy * sn, dx * sn + dy * cs
    o = 0 if x >= 0.0 else 6
    return cell_distance(p, x, y, 0.5 * (rims[o, c] + rims[o, c + 1]),
                         0.5 * (rims[o + 1, c] + rims[o + 1, c + 1]),
                         0.5 * (rims[o + 2, c] + rims[o + 2, c + 1]),
                         0.5 * (rims[o + 3, c] + rims[o + 3, c + 1]),
                         0.5 * (rims[o + 4, c] + rims[o + 4, c + 1]),
                         0.5 * (rims[o + 5, c] + rims[o + 5, c + 1]))


@_jit
def _brent_max(p, hp, rims, c, px, py, fa, fb, lip, floor, xtol):
    """Largest depth of (px, py) in scan cell ``c`` by Brent's method (parabolic steps,
    golden-section fallback) with a Lipschitz exit: the search stops as soon as the bracket's
    bound (its larger end value plus ``lip`` times half its width) cannot beat ``floor``.
    ``fa, fb``: the depths (or upper bounds of them) at the cell ends. Returns (t, depth)."""
    gold = 0.3819660112501051
    a = hp[0, c]
    b = hp[0, c + 1]
    x = a + gold * (b - a)
    fx = _depth_in_cell(p, hp, rims, c, px, py, x)
    w, fw, v, fv = x, fx, x, fx
    d = 0.0
    e = 0.0
    for _ in range(200):
        if max(fa, fb, fx) + lip * 0.5 * (b - a) <= floor:
            break
        xm = 0.5 * (a + b)
        tol2 = 2.0 * xtol
        if abs(x - xm) <= tol2 - 0.5 * (b - a):
            break
        golden = True
        if abs(e) > xtol:
            # parabola through x, w, v (maximisation: of -f)
            r = (x - w) * (fv - fx)
            q = (x - v) * (fw - fx)
            pp = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                pp = -pp
            q = abs(q)
            etemp = e
            e = d
            if not (abs(pp) >= abs(0.5 * q * etemp) or pp <= q * (a - x) or pp >= q * (b - x)):
                d = pp / q
                u = x + d
                if u - a < tol2 or b - u < tol2:
                    d = xtol if xm >= x else -xtol
                golden = False
        if golden:
            e = (a - x) if x >= xm else (b - x)
            d = gold * e
        u = x + d if abs(d) >= xtol else x + (xtol if d > 0.0 else -xtol)
        fu = _depth_in_cell(p, hp, rims, c, px, py, u)
        if fu >= fx:
            if u >= x:
                a, fa = x, fx
            else:
                b, fb = x, fx
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a, fa = u, fu
            else:
                b, fb = u, fu
            if fu >= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu >= fv or v == x or v == w:
                v, fv = u, fu
    return x, fx


@_jit
def _search(pts, p, hp, cs, rims, speed, tol, decide, xtol, out_d, out_t, out_exact):
    """The contact test of every point (docs/theory.md section 4): the scan over the poses of
    ``hp`` with box bounds for far poses, the decision, and the refinement of the cells whose
    Lipschitz bound can beat the best value so far, best bound first. ``cs``: rows cos psi,
    sin psi of the scan poses; ``speed``: |o2_t|. ``decide``: stop at a cover deeper than
    ``tol`` (the depth is then a lower bound, ``out_exact`` False)."""
    m = hp.shape[1]
    dt = hp[0, 1] - hp[0, 0]
    d = np.empty(m)
    lip = np.empty(m)
    exact = np.empty(m, dtype=np.bool_)
    box = np.empty(m)
    bound = np.empty(m - 1)
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        lmax = 0.0
        for k in range(m):
            dx, dy = px - hp[3, k], py - hp[4, k]
            x = dx * cs[0, k] - dy * cs[1, k]
            y = dx * cs[1, k] + dy * cs[0, k]
            lip[k] = abs(hp[2, k]) * math.sqrt(dx * dx + dy * dy) + speed[k]
            lmax = max(lmax, lip[k])
            gx = x - rims[4, k] if x >= 0.0 else -x - rims[10, k]
            gx = max(gx, 0.0)
            gy = max(y - p[_YTIP], 0.0)
            box[k] = math.sqrt(gx * gx + gy * gy)
            d[k] = x          # keep the S1 point for the exact distances below
            exact[k] = False
        near_any = False
        for k in range(m):
            if box[k] <= 2.0 * lmax * dt:
                near_any = True
                break
        best = -np.inf
        kbest = 0
        for k in range(m):
            if box[k] <= 2.0 * lmax * dt or not near_any:
                x = d[k]
                dx, dy = px - hp[3, k], py - hp[4, k]
                y = dx * cs[1, k] + dy * cs[0, k]
                o = 0 if x >= 0.0 else 6
                d[k] = cell_distance(p, x, y, rims[o, k], rims[o + 1, k], rims[o + 2, k],
                                     rims[o + 3, k], rims[o + 4, k], rims[o + 5, k])
                exact[k] = True
                if d[k] > best:
                    best = d[k]
                    kbest = k
            else:
                d[k] = -box[k]
        out_t[i] = hp[0, kbest]
        if decide and best > tol:
            out_d[i] = best
            out_exact[i] = False
            continue
        for k in range(m - 1):
            lc = max(lip[k], lip[k + 1])
            bound[k] = max(d[k], d[k + 1]) + lc * dt / 2 * 1.05
        order = np.argsort(-bound)
        stopped = False
        for j in range(m - 1):
            c = order[j]
            if bound[c] <= best:
                break
            lc = max(lip[c], lip[c + 1]) * 1.05
            t, v = _brent_max(p, hp, rims, c, px, py, d[c], d[c + 1], lc, best, xtol)
            if v > best:
                best = v
                out_t[i] = t
                if decide and best > tol:
                    stopped = True
                    break
        out_d[i] = best
        out_exact[i] = not stopped


def compiled():
    """The compiled copy of this module (its ``cell_distance`` and ``_search`` are numba
    functions), or None when numba is missing or ``GEARCAD_PURE`` is set."""
    if "ns" in _STATE:
        return _STATE["ns"]
    ns = None
    if not os.environ.get("GEARCAD_PURE"):
        try:
            import numba
        except ImportError:
            numba = None
        if numba is not None:
            import importlib.util

            spec = importlib.util.spec_from_file_location(__name__ + "_compiled", __file__)
            ns = importlib.util.module_from_spec(spec)
            ns.JIT = numba.njit(cache=True, nogil=True, error_model="numpy")
            # registered, so that numba's cache can find the module again when it loads
            sys.modules[spec.name] = ns
            spec.loader.exec_module(ns)
    _STATE["ns"] = ns
    return ns
