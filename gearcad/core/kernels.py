"""Compiled kernels of the contact test (docs/theory.md section 4, "The contact test") and of
the 2D clearance check's signed distance to the CS window (section 6).

The per-point signed distance to the FS tooth cell, the search for a point's deepest
penetration over the poses of one lobe (scan, bounds, decision and refinement) and the signed
distance to a chain of arcs and lines, written once as scalar Python on plain floats and
arrays. With numba installed (``gearcad[fast]``) they are compiled on first use
(``cache=True``: a fresh process loads the machine code from ``__pycache__`` instead of
compiling it again); without numba, or with ``GEARCAD_PURE=1`` in the environment,
:mod:`gearcad.core.conjugate` runs its numpy formulation of the same test, which gives the same
depths to rounding and the same contact flags (tested against each other).

numba is imported here only, and only when a kernel is first asked for: importing the core
loads numpy and scipy only.

The cell outline is passed as one float array (:func:`outline_params`) and the rims of the
scan poses as a (24, M) table (:func:`rim_table`), so that the kernels take arrays and floats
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


def rim_table(profile, rim_right, rim_left, mid: bool = False) -> np.ndarray:
    """Per pose, the rim of the right side, then that of the left side mirrored to ``x1 > 0``,
    12 rows each: R, cy, E_x, E_y, M_x, M_y, then the unit vectors from Of to E, from the rim
    centre to M and from the rim centre to E. ``mid``: the rims midway across each scan cell
    (the mean of its two ends), (24, M - 1) instead of (24, M)."""
    of = profile.Of
    rows = []
    for r, sign in ((rim_right, 1.0), (rim_left, -1.0)):
        base = [r.radius, r.center_y, sign * r.joint[:, 0], r.joint[:, 1], sign * r.end[:, 0],
                r.end[:, 1]]
        if mid:
            base = [0.5 * (v[1:] + v[:-1]) for v in base]
        R, cy, ex, ey, mx, my = base
        rows += base
        for vx, vy in ((ex - of[0], ey - of[1]), (mx, my - cy), (ex, ey - cy)):
            n = np.hypot(vx, vy)
            rows += [vx / n, vy / n]
    return np.ascontiguousarray(np.stack(rows), dtype=float)


# ---------------------------------------------------------------------------------------------
# scalar kernels (plain Python; compiled by numba when available)


@_jit
def _arc_distance2(px, py, ox, oy, r, c0, s0, c1, s1):
    """Squared distance of (px, py) from the arc about (ox, oy) of radius r from direction
    (c0, s0) counter-clockwise to (c1, s1), less than a half turn."""
    wx, wy = px - ox, py - oy
    if c0 * wy - s0 * wx >= 0.0 and wx * s1 - wy * c1 >= 0.0:
        g = math.sqrt(wx * wx + wy * wy) - r
        return g * g
    ex, ey = wx - r * c0, wy - r * s0
    fx, fy = wx - r * c1, wy - r * s1
    return min(ex * ex + ey * ey, fx * fx + fy * fy)


@_jit
def _lines_distance2(p, xa, y):
    """Squared distance of (xa, y), xa >= 0, from the half tip line and the straight piece."""
    ax, ay, ytip = p[_AX], p[_AY], p[_YTIP]
    u = min(max(xa / ax, 0.0), 1.0)
    gx, gy = xa - u * ax, y - ytip - u * (ay - ytip)
    d2 = gx * gx + gy * gy
    l2 = p[_L2]
    if l2 > 0.0:
        bx, by, dx, dy = p[_BX], p[_BY], p[_DX], p[_DY]
        u = min(max(((xa - bx) * dx + (y - by) * dy) / l2, 0.0), 1.0)
        gx, gy = xa - bx - u * dx, y - by - u * dy
        d2 = min(d2, gx * gx + gy * gy)
    return d2


@_jit
def _inside(p, xa, y, R, cy, ey, mx):
    """Inside the material: under the tip line and inside the flank (the concave arc continued
    down to E), or under the rim arc; within the cell's span."""
    if xa > mx:
        return False
    ry = y - cy
    if xa * xa + ry * ry <= R * R:
        return True
    ytip = p[_YTIP]
    if y > ytip or y < ey:
        return False
    yroot = p[_YROOT]
    if y >= yroot:
        if y >= p[_BY]:
            xf = p[_OAX] + math.sqrt(max(p[_RA] ** 2 - (y - p[_OAY]) ** 2, 0.0))
        elif y <= p[_CY]:
            xf = p[_OFX] - math.sqrt(max(p[_RF] ** 2 - (p[_OFY] - y) ** 2, 0.0))
        else:
            xf = p[_BX] + (p[_BY] - y) * p[_SLOPE]
    else:
        xf = p[_OFX] - math.sqrt(max(p[_RF] ** 2 - (p[_OFY] - y) ** 2, 0.0))
    return xa <= xf


@_jit
def cell_distance(p, x, y, rt, o, k):
    """Signed distance of the S1 point (x, y) from the outline of the FS tooth cell, positive
    inside, as :func:`gearcad.core.conjugate.cell_signed_distance`; the rim is column ``k`` of
    the table ``rt`` (:func:`rim_table`), rows from ``o`` (0: right side, 12: left side)."""
    xa = abs(x)
    R, cy, ey, mx = rt[o, k], rt[o + 1, k], rt[o + 3, k], rt[o + 4, k]
    d2 = _lines_distance2(p, xa, y)
    d2 = min(d2, _arc_distance2(xa, y, p[_OAX], p[_OAY], p[_RA], p[_CA0], p[_SA0], p[_CA1],
                                p[_SA1]))
    d2 = min(d2, _arc_distance2(xa, y, p[_OFX], p[_OFY], p[_RF], p[_CF0], p[_SF0],
                                rt[o + 6, k], rt[o + 7, k]))
    d2 = min(d2, _arc_distance2(xa, y, 0.0, cy, R, rt[o + 8, k], rt[o + 9, k], rt[o + 10, k],
                                rt[o + 11, k]))
    dist = math.sqrt(d2)
    return dist if _inside(p, xa, y, R, cy, ey, mx) else -dist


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
def _depth_in_cell(p, hp, rmid, c, px, py, t):
    psi, ox, oy = _pose_in_cell(hp, c, t)
    cs, sn = math.cos(psi), math.sin(psi)
    dx, dy = px - ox, py - oy
    x, y = dx * cs - dy * sn, dx * sn + dy * cs
    return cell_distance(p, x, y, rmid, 0 if x >= 0.0 else 12, c)


@_jit
def _brent_max(p, hp, rmid, c, px, py, fa, fb, lip, floor, xtol):
    """Largest depth of (px, py) in scan cell ``c`` by Brent's method (parabolic steps,
    golden-section fallback) with a Lipschitz exit: the search stops as soon as the bracket's
    bound (its larger end value plus ``lip`` times half its width) cannot beat ``floor``.
    ``fa, fb``: the depths (or upper bounds of them) at the cell ends. Returns (t, depth)."""
    gold = 0.3819660112501051
    a = hp[0, c]
    b = hp[0, c + 1]
    x = a + gold * (b - a)
    fx = _depth_in_cell(p, hp, rmid, c, px, py, x)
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
        fu = _depth_in_cell(p, hp, rmid, c, px, py, u)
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
def _sector_margin(px, py, ox, oy, c0, s0, c1, s1):
    """How far (px, py) lies inside the sector about (ox, oy) from direction (c0, s0)
    counter-clockwise to (c1, s1) (less than a half turn): the smaller distance to its two
    boundary lines, negative outside."""
    wx, wy = px - ox, py - oy
    return min(c0 * wy - s0 * wx, wx * s1 - wy * c1)


@_jit
def _flank_regime(p, x, y, rt, o, k, reach):
    """Whether everywhere within ``reach`` of the S1 point (x, y) the signed distance to the
    cell outline is that of one flank arc, ``sigma (rho - |q - O|)`` (convex arc: sigma = 1,
    material inside its circle; concave arc: sigma = -1): the point stays on its side of the
    tooth axis and inside the cell's span, inside the arc's sector (so that the arc's nearest
    point is inside the arc), and every other piece of the outline is farther than the arc by
    more than ``2 reach``. Returns (ok, sigma, ox, oy, rho); ``ok`` says only that the
    distance is the arc's, the caller checks the sign."""
    xa = abs(x)
    R, cy, mx = rt[o, k], rt[o + 1, k], rt[o + 4, k]
    if xa <= reach or xa + reach >= mx:
        return False, 0.0, 0.0, 0.0, 0.0
    d_lines = math.sqrt(_lines_distance2(p, xa, y))
    ofx, ofy, rf = p[_OFX], p[_OFY], p[_RF]
    ce, se = rt[o + 6, k], rt[o + 7, k]
    d_conc = math.sqrt(_arc_distance2(xa, y, ofx, ofy, rf, p[_CF0], p[_SF0], ce, se))
    d_conv = math.sqrt(_arc_distance2(xa, y, p[_OAX], p[_OAY], p[_RA], p[_CA0], p[_SA0],
                                      p[_CA1], p[_SA1]))
    d_rim = math.sqrt(_arc_distance2(xa, y, 0.0, cy, R, rt[o + 8, k], rt[o + 9, k],
                                     rt[o + 10, k], rt[o + 11, k]))
    if d_conv <= d_conc:
        other = min(d_lines, d_conc, d_rim)
        if (other > d_conv + 2.0 * reach and _sector_margin(
                xa, y, p[_OAX], p[_OAY], p[_CA0], p[_SA0], p[_CA1], p[_SA1]) > reach):
            return True, 1.0, p[_OAX], p[_OAY], p[_RA]
    else:
        other = min(d_lines, d_conv, d_rim)
        if (other > d_conc + 2.0 * reach
                and _sector_margin(xa, y, ofx, ofy, p[_CF0], p[_SF0], ce, se) > reach):
            return True, -1.0, ofx, ofy, rf
    return False, 0.0, 0.0, 0.0, 0.0


@_jit
def _cubic_bounds(c0, c1, c2, c3):
    """Bounds of |f'| and |f''| over s in [0, 1] of the cubic in Hermite form (values
    c0, c2 and scaled slopes c1, c3 at s = 0, 1), per unit s."""
    # monomial coefficients of f(s) = m0 + m1 s + m2 s^2 + m3 s^3
    m1 = c1
    m2 = -3.0 * c0 - 2.0 * c1 + 3.0 * c2 - c3
    m3 = 2.0 * c0 + c1 - 2.0 * c2 + c3
    return abs(m1) + 2.0 * abs(m2) + 3.0 * abs(m3), 2.0 * abs(m2) + 6.0 * abs(m3)


@_jit
def _cell_motion_bounds(hp, c):
    """Bounds over scan cell ``c`` of |psi'|, |psi''|, |o2'| and |o2''| of the Hermite cubics
    of the poses."""
    h = hp[0, c + 1] - hp[0, c]
    p1, p2 = _cubic_bounds(hp[1, c], hp[2, c] * h, hp[1, c + 1], hp[2, c + 1] * h)
    x1, x2 = _cubic_bounds(hp[3, c], hp[5, c] * h, hp[3, c + 1], hp[5, c + 1] * h)
    y1, y2 = _cubic_bounds(hp[4, c], hp[6, c] * h, hp[4, c + 1], hp[6, c + 1] * h)
    return (p1 / h, p2 / (h * h), math.sqrt(x1 * x1 + y1 * y1) / h,
            math.sqrt(x2 * x2 + y2 * y2) / (h * h))


@_jit
def _second_order_bound(p, hp, cs, rt, ka, kb, px, py, da, db, p1, p2, o1, o2):
    """An upper bound of the depth of (px, py) between scan poses ``ka`` and ``kb`` from the
    values ``da, db`` and the slopes at the two ends, where the depth is one flank arc's signed
    distance over the whole interval (:func:`_flank_regime`): ``d(t) <= d_k + d'_k (t - t_k)
    + K (t - t_k)^2 / 2`` from either end, with ``K`` the bound of the point's acceleration in
    the tooth frame (convex arc: the depth is a concave function of the point) plus
    ``V^2 / r_min`` for the concave arc. ``p1, p2, o1, o2``: bounds over the interval of
    |psi'|, |psi''|, |o2'|, |o2''|. Returns +inf where the regime does not hold."""
    h = hp[0, kb] - hp[0, ka]
    lever = 0.0
    for k in (ka, kb):
        dx, dy = px - hp[3, k], py - hp[4, k]
        lever = max(lever, math.sqrt(dx * dx + dy * dy))
    lever += o1 * h
    speed = p1 * lever + o1
    acc = (p2 + p1 * p1) * lever + 2.0 * p1 * o1 + o2
    reach = 1.01 * speed * h
    vals = np.empty(2)
    slopes = np.empty(2)
    kk = 0.0
    for j in range(2):
        k = ka if j == 0 else kb
        dx, dy = px - hp[3, k], py - hp[4, k]
        x = dx * cs[0, k] - dy * cs[1, k]
        y = dx * cs[1, k] + dy * cs[0, k]
        ok, sigma, ox, oy, rho = _flank_regime(p, x, y, rt, 0 if x >= 0.0 else 12, k, reach)
        if not ok:
            return np.inf
        d_end = da if j == 0 else db
        xa = abs(x)
        wx, wy = xa - ox, y - oy
        r = math.sqrt(wx * wx + wy * wy)
        hv = sigma * (rho - r)
        if hv * d_end < 0.0 or abs(abs(hv) - abs(d_end)) > 1e-12:
            return np.inf
        # velocity of the point in the tooth frame (x mirrored with the side)
        vx = -hp[2, k] * y - (cs[0, k] * hp[5, k] - cs[1, k] * hp[6, k])
        vy = hp[2, k] * x - (cs[1, k] * hp[5, k] + cs[0, k] * hp[6, k])
        if x < 0.0:
            vx = -vx
        vals[j] = hv
        slopes[j] = -sigma * (wx * vx + wy * vy) / r
        if sigma < 0.0:
            if r <= 2.0 * reach:
                return np.inf
            kk = max(kk, speed * speed / (r - reach))
    K = acc + kk
    ha, hb = vals[0], vals[1]
    sa, sb = slopes[0], slopes[1]
    pa_a, pb_b = ha, hb
    pa_b = ha + sa * h + 0.5 * K * h * h
    pb_a = hb - sb * h + 0.5 * K * h * h
    u = max(min(pa_a, pb_a), min(pa_b, pb_b))
    fa, fb = pa_a - pb_a, pa_b - pb_b
    if fa * fb < 0.0:
        tc = h * fa / (fa - fb)
        u = max(u, ha + sa * tc + 0.5 * K * tc * tc)
    return u


@_jit
def _scan_value(p, hp, cs, rt, px, py, k, thr):
    """Depth at scan pose ``k``: exact when the point is within ``thr`` of the cell's box,
    else minus the distance to the box (a bound from above). Returns (value, exact, gap),
    ``gap`` = |x1| - x_M, how far the point lies beyond the cell's span (negative inside)."""
    dx, dy = px - hp[3, k], py - hp[4, k]
    x = dx * cs[0, k] - dy * cs[1, k]
    y = dx * cs[1, k] + dy * cs[0, k]
    gap = x - rt[4, k] if x >= 0.0 else -x - rt[16, k]
    gx = max(gap, 0.0)
    gy = max(y - p[_YTIP], 0.0)
    box = math.sqrt(gx * gx + gy * gy)
    if box > thr:
        return -box, False, gap
    return cell_distance(p, x, y, rt, 0 if x >= 0.0 else 12, k), True, gap


@_jit
def _half(gap_a, gap_b, reach):
    """The share of an interval's width in its Lipschitz bound: one half where the depth is
    continuous over it, the whole width where the point may cross the edge of the cell's span
    inside it (the depth jumps there, and only the far end bounds it)."""
    if gap_a * gap_b <= 0.0 or abs(gap_a) <= reach or abs(gap_b) <= reach:
        return 1.0
    return 0.5


@_jit
def _search(pts, p, hp, cs, rt, rmid, speed, tol, decide, xtol, out_d, out_t, out_exact):
    """The contact test of every point (docs/theory.md section 4).

    A coarse scan every ``G`` poses bounds each group of ``G`` scan cells: the larger end
    value plus the group's Lipschitz bound times half its width, or, where one flank arc is
    nearest over the whole group, the second-order bound of :func:`_second_order_bound`. The
    groups that can beat the best value are scanned at every pose, and their cells whose bound
    (the smaller of the two) can beat it are refined by :func:`_brent_max`, best bound first,
    each against the best value so far. Poses far from the cell's box take the box distance (a
    bound from above). ``cs``: rows cos psi, sin psi of the scan poses; ``rt``, ``rmid``: the
    rims at the poses and across the cells (:func:`rim_table`); ``speed``: |o2_t|.
    ``decide``: stop at the first cover deeper than ``tol`` (the depth is then a lower bound,
    ``out_exact`` False)."""
    G = 8
    m = hp.shape[1]
    dt = hp[0, 1] - hp[0, 0]
    ng = (m - 1 + G - 1) // G
    # point-independent bounds of the motion per cell and per group
    cb = np.empty((4, m - 1))
    for c in range(m - 1):
        b1, b2, b3, b4 = _cell_motion_bounds(hp, c)
        cb[0, c], cb[1, c], cb[2, c], cb[3, c] = b1, b2, b3, b4
    gb = np.zeros((4, ng))
    gpsi = np.zeros(ng)
    gspd = np.zeros(ng)
    for c in range(m - 1):
        g = c // G
        for r in range(4):
            gb[r, g] = max(gb[r, g], cb[r, c])
        gpsi[g] = max(gpsi[g], abs(hp[2, c]), abs(hp[2, c + 1]))
        gspd[g] = max(gspd[g], speed[c], speed[c + 1])
    psimax = np.abs(hp[2]).max()
    spdmax = speed.max()
    omax = 0.0
    for k in range(m):
        omax = max(omax, math.sqrt(hp[3, k] ** 2 + hp[4, k] ** 2))
    d = np.empty(m)
    gaps = np.empty(m)
    lever = np.empty(m)
    done = np.zeros(m, dtype=np.bool_)
    gbound = np.empty(ng)
    bound = np.empty(m - 1)
    cells = np.empty(m - 1, dtype=np.int64)
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        # the distance below which a pose gets the exact depth: twice a bound of the point's
        # speed relative to the tooth over one cell
        thr = 2.0 * (psimax * (math.sqrt(px * px + py * py) + omax) + spdmax) * dt
        for k in range(m):
            done[k] = False
        best = -np.inf
        kbest = 0
        decided = False
        # coarse scan
        for g in range(ng + 1):
            k = min(g * G, m - 1)
            v, ex, gp = _scan_value(p, hp, cs, rt, px, py, k, thr)
            d[k] = v
            gaps[k] = gp
            done[k] = True
            if ex and v > best:
                best, kbest = v, k
                if decide and best > tol:
                    decided = True
                    break
        if not decided and best == -np.inf:
            # no pose near the box: every pose exact
            for k in range(m):
                v, ex, gp = _scan_value(p, hp, cs, rt, px, py, k, np.inf)
                d[k] = v
                gaps[k] = gp
                done[k] = True
                if v > best:
                    best, kbest = v, k
            decided = decide and best > tol
        out_t[i] = hp[0, kbest]
        if decided:
            out_d[i] = best
            out_exact[i] = False
            continue
        for k in range(m):
            if done[k]:
                lever[k] = math.sqrt((px - hp[3, k]) ** 2 + (py - hp[4, k]) ** 2)
        for g in range(ng):
            a = g * G
            b = min(a + G, m - 1)
            # the Lipschitz bound over the group: the lever grows by at most |o2_t| (b - a) dt
            lg = gpsi[g] * (max(lever[a], lever[b]) + gspd[g] * (b - a) * dt) + gspd[g]
            w = lg * (b - a) * dt * 1.05
            gbound[g] = max(d[a], d[b]) + w * _half(gaps[a], gaps[b], w)
            if gbound[g] > best:
                gbound[g] = min(gbound[g], _second_order_bound(
                    p, hp, cs, rt, a, b, px, py, d[a], d[b], gb[0, g], gb[1, g], gb[2, g],
                    gb[3, g]))
        # fine scan of the groups that can beat the best value
        for g in range(ng):
            if gbound[g] <= best:
                continue
            for k in range(g * G + 1, min(g * G + G, m - 1)):
                v, ex, gp = _scan_value(p, hp, cs, rt, px, py, k, thr)
                d[k] = v
                gaps[k] = gp
                done[k] = True
                lever[k] = math.sqrt((px - hp[3, k]) ** 2 + (py - hp[4, k]) ** 2)
                if ex and v > best:
                    best, kbest = v, k
        out_t[i] = hp[0, kbest]
        if decide and best > tol:
            out_d[i] = best
            out_exact[i] = False
            continue
        nc = 0
        for c in range(m - 1):
            if gbound[c // G] > best and done[c] and done[c + 1]:
                lc = abs(hp[2, c]) * max(lever[c], lever[c + 1]) + max(speed[c], speed[c + 1])
                lc = max(lc, abs(hp[2, c + 1]) * max(lever[c], lever[c + 1])
                         + max(speed[c], speed[c + 1]))
                w = lc * dt * 1.05
                bc = max(d[c], d[c + 1]) + w * _half(gaps[c], gaps[c + 1], w)
                if bc > best:
                    bc = min(bc, _second_order_bound(p, hp, cs, rt, c, c + 1, px, py, d[c],
                                                     d[c + 1], cb[0, c], cb[1, c], cb[2, c],
                                                     cb[3, c]))
                if bc > best:
                    cells[nc] = c
                    bound[nc] = -bc
                    nc += 1
        order = np.argsort(bound[:nc])
        stopped = False
        for j in range(nc):
            c = cells[order[j]]
            if -bound[order[j]] <= best:
                break
            lc = (max(abs(hp[2, c]), abs(hp[2, c + 1])) * max(lever[c], lever[c + 1])
                  + max(speed[c], speed[c + 1])) * 1.05
            lc *= 2.0 * _half(gaps[c], gaps[c + 1], lc * dt)
            t, v = _brent_max(p, hp, rmid, c, px, py, d[c], d[c + 1], lc, best, xtol)
            if v > best:
                best = v
                out_t[i] = t
                if decide and best > tol:
                    stopped = True
                    break
        out_d[i] = best
        out_exact[i] = not stopped


# ---------------------------------------------------------------------------------------------
# signed distance to a chain of arcs and lines (the CS window of the 2D clearance check)


def chain_table(chain) -> np.ndarray:
    """The primitives of a chain as rows kind (0 line, 1 arc), start x, y, end x, y, centre
    x, y, radius, sweep sign: (n, 9)."""
    from gearcad.core.geometry2d import Arc

    rows = []
    for prim in chain:
        sx, sy = prim.start
        ex, ey = prim.end
        if isinstance(prim, Arc):
            cx, cy = prim.center
            rows.append((1.0, sx, sy, ex, ey, cx, cy, prim.radius,
                         1.0 if prim.sweep >= 0 else -1.0))
        else:
            rows.append((0.0, sx, sy, ex, ey, 0.0, 0.0, 0.0, 0.0))
    return np.ascontiguousarray(np.array(rows, dtype=float).reshape(-1, 9))


@_jit
def _region_sdf(px, py, tab, vertices, vsign, out):
    """Signed distance of the points (px, py) to the chain ``tab`` (:func:`chain_table`),
    positive on the right of it: the loop of :class:`gearcad.checks.clearance.RegionSDF`, one
    point at a time."""
    n = tab.shape[0]
    for i in range(px.shape[0]):
        x, y = px[i], py[i]
        best = np.inf
        signed = 0.0
        vx, vy = x - vertices[0, 0], y - vertices[0, 1]
        ds = math.sqrt(vx * vx + vy * vy)
        for j in range(n):
            sx, sy, ex, ey = tab[j, 1], tab[j, 2], tab[j, 3], tab[j, 4]
            vx, vy = x - vertices[j + 1, 0], y - vertices[j + 1, 1]
            de = math.sqrt(vx * vx + vy * vy)
            if tab[j, 0] == 1.0:
                cx, cy, sg = tab[j, 5], tab[j, 6], tab[j, 8]
                rx, ry = x - cx, y - cy
                r = math.sqrt(rx * rx + ry * ry)
                on = (sg * ((sx - cx) * ry - (sy - cy) * rx) >= 0.0
                      and sg * (rx * (ey - cy) - ry * (ex - cx)) >= 0.0)
                ext = sg * (r - tab[j, 7])
            else:
                dx, dy = ex - sx, ey - sy
                l2 = dx * dx + dy * dy
                u = ((x - sx) * dx + (y - sy) * dy) / l2
                on = u >= 0.0 and u <= 1.0
                ext = -(dx * (y - sy) - dy * (x - sx)) / math.sqrt(l2)
            use_s = ds <= de
            if on:
                d = abs(ext)
            else:
                d = ds if use_s else de
            if d < best:
                vs = vsign[j] if use_s else vsign[j + 1]
                if on or vs == 0.0:
                    sgn = 1.0 if ext > 0.0 else (-1.0 if ext < 0.0 else 0.0)
                else:
                    sgn = vs
                best = d
                signed = sgn * d
            ds = de
        out[i] = signed


# ---------------------------------------------------------------------------------------------
# the meshing function on the scan grid of the conjugate solve


@_jit
def _mesh_scan(a, nx, ny, psi_t, qx, qy, out):
    """``out[i, j] = a_i psi_t_j + nx_i qx_j + ny_i qy_j``, summed in the order of the numpy
    formulation (:func:`gearcad.core.meshing_equation.scan_matrix`): the same numbers."""
    for i in range(out.shape[0]):
        ai, bi, ci = a[i], nx[i], ny[i]
        for j in range(out.shape[1]):
            out[i, j] = ai * psi_t[j] + bi * qx[j] + ci * qy[j]


# ---------------------------------------------------------------------------------------------
# the mesh check of the built parts: clearances of two section polylines


@_jit
def _block_disks(v, K, cx, cy, cr):
    """Per block of ``K`` segments of the polyline ``v`` (n, 2): the centre (``cx``, ``cy``)
    of its vertices' bounding box and the largest distance ``cr`` of a vertex from it, a disk
    that holds the block's segments."""
    n = v.shape[0] - 1
    for j in range(cx.shape[0]):
        i0 = j * K
        i1 = min(n, i0 + K)
        x0, x1, y0, y1 = v[i0, 0], v[i0, 0], v[i0, 1], v[i0, 1]
        for i in range(i0 + 1, i1 + 1):
            x0, x1 = min(x0, v[i, 0]), max(x1, v[i, 0])
            y0, y1 = min(y0, v[i, 1]), max(y1, v[i, 1])
        mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        r = 0.0
        for i in range(i0, i1 + 1):
            dx, dy = v[i, 0] - mx, v[i, 1] - my
            r = max(r, math.sqrt(dx * dx + dy * dy))
        cx[j], cy[j], cr[j] = mx, my, r


@_jit
def _nearest_in_block(px, py, v, j, K, best, seg, uu):
    """Fold the segments of block ``j`` of ``v`` into the nearest (squared distance ``best``,
    segment ``seg``, clamped parameter ``uu``) of the point; the lower index wins a tie. The
    arithmetic is that of :func:`gearcad.checks.polyline_distance._point_segment`."""
    n = v.shape[0] - 1
    for k in range(j * K, min(n, j * K + K)):
        ax, ay = v[k, 0], v[k, 1]
        dx, dy = v[k + 1, 0] - ax, v[k + 1, 1] - ay
        l2 = dx * dx + dy * dy
        inv = 1.0 / l2 if l2 > 0 else 0.0
        wx, wy = px - ax, py - ay
        u = min(max((wx * dx + wy * dy) * inv, 0.0), 1.0)
        qx, qy = wx - u * dx, wy - u * dy
        d2 = qx * qx + qy * qy
        if d2 < best or (d2 == best and k < seg):
            best, seg, uu = d2, k, u
    return best, seg, uu


@_jit
def _polyline_signed(px, py, v, sign, K, cx, cy, cr, start):
    """Signed distance of the point (``px``, ``py``) to the polyline ``v`` with the corner
    signs ``sign`` (:func:`gearcad.checks.polyline_distance.signed_distance`: the nearest
    segment, lowest index first; the corner's sign at a vertex, else the segment's side) and
    the nearest segment. The blocks of ``K`` segments (disks ``cx``, ``cy``, ``cr``) are
    measured from block ``start`` on, only where their disk comes within the best distance:
    exact."""
    best, seg, uu = _nearest_in_block(px, py, v, start, K, np.inf, -1, 0.0)
    reach = math.sqrt(best)
    for j in range(cx.shape[0]):
        if j == start:
            continue
        dx, dy = px - cx[j], py - cy[j]
        t = reach + cr[j] + 1e-12
        if dx * dx + dy * dy > t * t:
            continue
        b0 = best
        best, seg, uu = _nearest_in_block(px, py, v, j, K, best, seg, uu)
        if best < b0:
            reach = math.sqrt(best)
    ax, ay = v[seg, 0], v[seg, 1]
    dx, dy = v[seg + 1, 0] - ax, v[seg + 1, 1] - ay
    wx, wy = px - ax, py - ay
    side = -1.0 if dx * wy - dy * wx > 0 else 1.0
    vs = 0.0
    if uu <= 0.0:
        vs = sign[seg]
    elif uu >= 1.0:
        vs = sign[seg + 1]
    return (vs if vs != 0.0 else side) * math.sqrt(best), seg


@_jit
def _corner_signs(v, out):
    """:func:`gearcad.checks.polyline_distance.corner_signs` of one polyline."""
    n = v.shape[0]
    out[0] = 0.0
    out[n - 1] = 0.0
    for i in range(1, n - 1):
        ax, ay = v[i, 0] - v[i - 1, 0], v[i, 1] - v[i - 1, 1]
        bx, by = v[i + 1, 0] - v[i, 0], v[i + 1, 1] - v[i, 1]
        c = ax * by - ay * bx
        out[i] = 1.0 if c > 0 else (-1.0 if c < 0 else 0.0)


@_jit
def _parts_clearance(placed, axis, cs, cs_sign, g_cs, g_r, g_l, K, lo, hi, right, left):
    """Signed clearance of the right (vertices 0 .. ``axis``) and left (``axis`` .. end) side
    of the placed FS polylines ``placed[lo:hi]`` (B, n, 2) against the CS polyline ``cs``
    (m, 2), both in S2 (:func:`gearcad.checks.parts_check._side_clearance`): per side the
    least signed distance of its vertices to the CS, and of the CS vertices within the
    tooth's polar sector [``g_l``, ``g_r``] whose nearest FS segment lies on that side to the
    FS."""
    n = placed.shape[1]
    m = cs.shape[0]
    nbc = (m - 1 + K - 1) // K
    ccx, ccy, ccr = np.empty(nbc), np.empty(nbc), np.empty(nbc)
    _block_disks(cs, K, ccx, ccy, ccr)
    nbf = (n - 1 + K - 1) // K
    fcx, fcy, fcr = np.empty(nbf), np.empty(nbf), np.empty(nbf)
    fsg = np.empty(n)
    for b in range(lo, hi):
        v = placed[b]
        _block_disks(v, K, fcx, fcy, fcr)
        _corner_signs(v, fsg)
        r_best, l_best = np.inf, np.inf
        start = 0
        for i in range(n):
            sd, seg = _polyline_signed(v[i, 0], v[i, 1], cs, cs_sign, K, ccx, ccy, ccr, start)
            start = seg // K
            if i <= axis:
                r_best = min(r_best, sd)
            if i >= axis:
                l_best = min(l_best, sd)
        start = 0
        for k in range(m):
            g = g_cs[k]
            if g < g_l[b] or g > g_r[b]:
                continue
            sd, seg = _polyline_signed(cs[k, 0], cs[k, 1], v, fsg, K, fcx, fcy, fcr, start)
            start = seg // K
            if seg < axis:
                r_best = min(r_best, sd)
            else:
                l_best = min(l_best, sd)
        right[b], left[b] = r_best, l_best


# ---------------------------------------------------------------------------------------------
# the 2D clearance check: candidate points of an FS side and distances of the CS corners


@_jit
def _candidate_points(ends, arc_c, arc_r, arc_sd, arc_ed, arc_sg, cen, nor, line_a, line_d,
                      line_l2, cos, sin, ox, oy, idx, x2, y2):
    """The loop of :meth:`gearcad.checks.clearance.ClearanceEngine._candidates` and the
    S1 -> S2 transform of :meth:`~gearcad.checks.clearance.ClearanceEngine.side_clearance`,
    one pose at a time, with the same arithmetic in the same order (the same points to the
    bit): every end point, the points of each FS arc
    on the directions to the CS circle centres and along the CS line normals (both senses,
    where abreast of the arc), the feet of the perpendiculars from the centres on the FS
    lines. Writes pose index and S2 point of each candidate; returns their number."""
    k = 0
    for m in range(cos.shape[0]):
        c, s, o0, o1 = cos[m], sin[m], ox[m], oy[m]
        for e in range(ends.shape[0]):
            q0, q1 = ends[e, m, 0], ends[e, m, 1]
            idx[k] = m
            x2[k] = q0 * c + q1 * s + o0
            y2[k] = -q0 * s + q1 * c + o1
            k += 1
        for a in range(arc_r.shape[0]):
            cx0, cy0, ra, sg = arc_c[a, m, 0], arc_c[a, m, 1], arc_r[a, m], arc_sg[a]
            sdx, sdy, edx, edy = arc_sd[a, m, 0], arc_sd[a, m, 1], arc_ed[a, m, 0], arc_ed[a, m, 1]
            for j in range(cen.shape[0] + nor.shape[0]):
                if j < cen.shape[0]:
                    vx, vy = cen[j, 0, m] - cx0, cen[j, 1, m] - cy0
                    n = np.sqrt(vx * vx + vy * vy)
                    dx, dy = vx / n, vy / n
                else:
                    dx, dy = nor[j - cen.shape[0], 0, m], nor[j - cen.shape[0], 1, m]
                ts = sg * (sdx * dy - sdy * dx)
                te = sg * (dx * edy - dy * edx)
                for sign in (1.0, -1.0):
                    if (sign > 0 and ts >= 0 and te >= 0) or (sign < 0 and ts <= 0 and te <= 0):
                        q0, q1 = cx0 + ra * (sign * dx), cy0 + ra * (sign * dy)
                        idx[k] = m
                        x2[k] = q0 * c + q1 * s + o0
                        y2[k] = -q0 * s + q1 * c + o1
                        k += 1
        for li in range(line_l2.shape[0]):
            a0, a1, d0, d1, l2 = line_a[li, 0], line_a[li, 1], line_d[li, 0], line_d[li, 1], \
                line_l2[li]
            for j in range(cen.shape[0]):
                u = ((cen[j, 0, m] - a0) * d0 + (cen[j, 1, m] - a1) * d1) / l2
                if u > 0 and u < 1:
                    q0, q1 = a0 + u * d0, a1 + u * d1
                    idx[k] = m
                    x2[k] = q0 * c + q1 * s + o0
                    y2[k] = -q0 * s + q1 * c + o1
                    k += 1
    return k


@_jit
def _corner_distances(q, xm, line_a, line_b, arc_c, arc_r, arc_sd, arc_ed, arc_sg, where,
                      dist):
    """The unsigned distances of
    :meth:`gearcad.checks.clearance.ClearanceEngine._corner_clearance`, one corner and pose
    at a time, with the arithmetic of :func:`gearcad.core.geometry2d.segment_distance`
    and :func:`~gearcad.core.geometry2d.arc_distance` in the same order: for the corners
    ``q`` (V, M, 2) within the span ``0 <= x1 <= xm`` of their pose, the distance to the FS
    side's lines and arcs. Writes the flat index ``v M + m`` and the distance of each; returns
    their number."""
    V, M = q.shape[0], q.shape[1]
    k = 0
    for v in range(V):
        for m in range(M):
            x, y = q[v, m, 0], q[v, m, 1]
            if not (x >= 0 and x <= xm[m]):
                continue
            d = np.inf
            for li in range(line_a.shape[0]):
                a0, a1 = line_a[li, 0], line_a[li, 1]
                dx, dy = line_b[li, 0] - a0, line_b[li, 1] - a1
                l2 = dx * dx + dy * dy
                u = 0.0
                if l2 > 0:
                    u = ((x - a0) * dx + (y - a1) * dy) / l2
                    if u < 0.0:
                        u = 0.0
                    elif u > 1.0:
                        u = 1.0
                e = np.hypot(x - a0 - u * dx, y - a1 - u * dy)
                # np.minimum of the two (a NaN wins)
                d = e if li == 0 or not (d <= e or d != d) else d
            for a in range(arc_r.shape[0]):
                sg = arc_sg[a]
                vx, vy = x - arc_c[a, m, 0], y - arc_c[a, m, 1]
                sx, sy = arc_sd[a, m, 0], arc_sd[a, m, 1]
                ex, ey = arc_ed[a, m, 0], arc_ed[a, m, 1]
                if sg * (sx * vy - sy * vx) >= 0 and sg * (vx * ey - vy * ex) >= 0:
                    e = np.abs(np.hypot(vx, vy) - arc_r[a, m])
                else:
                    e0, e1 = np.hypot(vx - sx, vy - sy), np.hypot(vx - ex, vy - ey)
                    e = e0 if (e0 <= e1 or e0 != e0) else e1
                d = d if (d <= e or d != d) else e
            where[k] = v * M + m
            dist[k] = d
            k += 1
    return k


def compiled():
    """The compiled copy of this module (its ``cell_distance``, ``_search``, ``_region_sdf``,
    ``_mesh_scan``, ``_parts_clearance``, ``_candidate_points`` and ``_corner_distances`` are
    numba functions), or None when numba is missing or ``GEARCAD_PURE`` is set."""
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
