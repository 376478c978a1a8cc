"""Conjugate solve: every root of the meshing equation over one lobe, branch labels, and the
contact test (docs/theory.md section 4).

For each profile sample ``s`` the meshing function is scanned over a grid of the motion
parameter across one lobe (one matrix product for all samples), every sign change is
bracketed, and all brackets are refined together by a vectorised safeguarded secant iteration on the chosen
theory's form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.design import Design
from gearcad.core.kinematics import Kinematics, make_kinematics
from gearcad.core.meshing_equation import THEORIES, scan_matrix
from gearcad.core.profile import ToothProfile
from gearcad.core.rim import inside_side

DEFAULT_SCAN = 1024        # grid cells over one lobe
GOLDEN_ITERATIONS = 20     # golden-section steps per refined cell of the contact test
COVER_TOL = 1e-6           # mm: a root covered deeper than this by another tooth position is no
#                            contact. Shallower covers sit at the ends of contact regions, below
#                            the scale of meshing clearances (~1 um); each root's cover depth (the
#                            Euclidean maximum, :func:`max_depth`) is reported, so a stricter
#                            reading is one comparison away.


@dataclass(frozen=True)
class Roots:
    """All roots of the meshing equation, one row each (right flank)."""

    s: np.ndarray          # arc length on the FS flank, mm
    segment: np.ndarray    # 0 convex, 1 tangent, 2 concave
    branch: np.ndarray     # 1, 2, ... counted from the major axis outward
    t: np.ndarray          # motion parameter at the root (phi1 exact, phi approximate)
    phi1: np.ndarray       # polar angle of the tooth origin, rad
    xy: np.ndarray         # (K, 2) conjugate point in S2, mm
    normal: np.ndarray     # (K, 2) common normal in S2 (out of the FS tooth)
    residual: np.ndarray   # meshing function at the root

    def __len__(self) -> int:
        return int(self.s.size)

    @property
    def radius(self) -> np.ndarray:
        return np.hypot(self.xy[:, 0], self.xy[:, 1])


def _scan_grid(kin: Kinematics, cells: int) -> np.ndarray:
    lo, hi = kin.lobe
    # half-cell offset keeps grid points off t = 0 and off the lobe ends
    return lo + (np.arange(cells) + 0.5) * (hi - lo) / cells


def flank_geometry(profile: ToothProfile, s: np.ndarray, flank: str = "right"):
    """Points, tangents, normals and segments of the right flank, or of its mirror image (the
    left flank, ``x1 -> -x1``; the tangent is turned so that the normal is still (-T_y, T_x))."""
    r1, tan1, nor1, _, seg = profile.evaluate(s)
    if flank == "left":
        r1 = r1 * [-1.0, 1.0]
        nor1 = nor1 * [-1.0, 1.0]
        tan1 = tan1 * [1.0, -1.0]
    elif flank != "right":
        raise ValueError(f"flank = {flank!r}: must be 'right' or 'left'")
    return r1, tan1, nor1, seg


def solve_roots(design: Design, profile: ToothProfile, s: np.ndarray, principle="exact",
                theory="envelope", cells: int = DEFAULT_SCAN, kin: Kinematics | None = None,
                xtol: float = 1e-14, flank: str = "right") -> Roots:
    """Every root over one lobe for every sample ``s`` (vectorised bracketing + refinement)."""
    if theory not in THEORIES:
        raise ValueError(f"theory = {theory!r}: must be 'envelope' or 'kinematic'")
    kin = kin if kin is not None else make_kinematics(design, principle)
    s = np.asarray(s, dtype=float)
    r1, tan1, nor1, seg = flank_geometry(profile, s, flank)
    grid = _scan_grid(kin, cells)
    pose = kin.pose(grid, increasing=True)
    f = scan_matrix(r1[:, 0], r1[:, 1], nor1[:, 0], nor1[:, 1], pose.psi, pose.psi_t,
                    pose.o2_t[0], pose.o2_t[1])
    sign = np.signbit(f)
    flat = np.flatnonzero(np.logical_xor(sign[:, 1:], sign[:, :-1]))
    i_s, i_t = np.divmod(flat, cells - 1)
    t_lo, t_hi = grid[i_t], grid[i_t + 1]
    anchor_t = t_lo
    anchor_F = pose.phi[i_t]
    eq = THEORIES[theory]
    use_tangent = theory == "envelope"
    a1 = tan1 if use_tangent else nor1

    def fun(t, x1, y1, ax, ay, g0, f0):
        p = kin.pose(t, anchor=(g0, f0))
        return eq(x1, y1, ax, ay, p.psi, p.psi_t, p.o2_t[0], p.o2_t[1])

    args = (r1[i_s, 0], r1[i_s, 1], a1[i_s, 0], a1[i_s, 1], anchor_t, anchor_F)
    t_root, f_root = refine_brackets(fun, t_lo, t_hi, f[i_s, i_t], f[i_s, i_t + 1], args, xtol)
    p = kin.pose(t_root, anchor=(anchor_t, anchor_F))
    sel = r1[i_s]
    c, sn = np.cos(p.psi), np.sin(p.psi)
    xy = np.stack([sel[:, 0] * c + sel[:, 1] * sn + p.o2[0],
                   -sel[:, 0] * sn + sel[:, 1] * c + p.o2[1]], axis=1)
    nn = nor1[i_s]
    n2 = np.stack([nn[:, 0] * c + nn[:, 1] * sn, -nn[:, 0] * sn + nn[:, 1] * c], axis=1)
    # branches: per sample, roots ordered by distance from the major axis
    order = np.lexsort((np.abs(t_root), i_s))
    i_s, t_root = i_s[order], t_root[order]
    first = np.r_[0, np.flatnonzero(np.diff(i_s)) + 1]
    counts = np.diff(np.r_[first, i_s.size])
    branch = np.arange(i_s.size) - np.repeat(first, counts) + 1
    return Roots(s=s[i_s], segment=seg[i_s], branch=branch, t=t_root, phi1=p.phi1[order],
                 xy=xy[order], normal=n2[order], residual=f_root[order])


def refine_brackets(fun, a, b, fa, fb, args, xtol: float = 1e-14, maxiter: int = 60):
    """Vectorised safeguarded secant refinement of brackets [a, b] with ``fa * fb < 0``.

    Each step is the secant through the last two iterates (order 1.6); a step that would leave
    the current bracket falls back to regula falsi on the bracket, and the bracket shrinks to
    keep a sign change, so every root stays inside its scan cell. The scan values may come
    from a different, algebraically identical form of ``fun``: only their signs and sizes at
    the bracket ends are used to start."""
    a = np.asarray(a, dtype=float).copy()
    b = np.asarray(b, dtype=float).copy()
    fa = np.asarray(fa, dtype=float).copy()
    fb = np.asarray(fb, dtype=float).copy()
    # previous and current iterates: start from the bracket ends
    xp, fp = a.copy(), fa.copy()
    x, fx = b.copy(), fb.copy()
    active = np.arange(a.size)
    for _ in range(maxiter):
        if active.size == 0:
            break
        aa, bb, ffa, ffb = a[active], b[active], fa[active], fb[active]
        x0, f0, x1, f1 = xp[active], fp[active], x[active], fx[active]
        den = f1 - f0
        sec = x1 - f1 * (x1 - x0) / np.where(den != 0, den, 1.0)
        lo, hi = np.minimum(aa, bb), np.maximum(aa, bb)
        ok = (den != 0) & (sec > lo) & (sec < hi)
        dab = ffb - ffa
        falsi = bb - ffb * (bb - aa) / np.where(dab != 0, dab, 1.0)
        c = np.where(ok, sec, np.where(dab != 0, falsi, 0.5 * (aa + bb)))
        fc = fun(c, *(v[active] for v in args))
        same_as_a = np.signbit(fc) == np.signbit(ffa)
        a[active] = np.where(same_as_a, c, aa)
        fa[active] = np.where(same_as_a, fc, ffa)
        b[active] = np.where(same_as_a, bb, c)
        fb[active] = np.where(same_as_a, ffb, fc)
        xp[active], fp[active] = x1, f1
        x[active], fx[active] = c, fc
        # the next secant step, predicted: when it is below xtol the root is found
        dfc = fc - f1
        nxt = np.abs(fc * (c - x1) / np.where(dfc != 0, dfc, 1.0))
        done = ((np.abs(c - x1) <= xtol) | (fc == 0) | (np.abs(bb - aa) <= xtol)
                | ((dfc != 0) & (nxt <= xtol)))
        active = active[~done]
    return x, fx


# ---------------------------------------------------------------------------------------------
# contact test


def cell_signed_distance(profile, x, y, rim_right, rim_left) -> np.ndarray:
    """Signed Euclidean distance of S1 points from the outline of one FS tooth cell (half tip
    line, flanks, concave arcs continued to the rim, rim arcs to the points midway to the
    neighbouring teeth), positive inside the material. ``x, y``: (N, M) over M poses;
    ``rim_right``, ``rim_left``: :class:`~gearcad.core.rim.RimArcs` of the M poses (ahead and
    behind). Points beyond a cell's span are outside it (they lie in a neighbouring tooth's
    cell, which is this tooth at another pose)."""
    th = profile.tooth
    right = x >= 0
    xa = np.abs(x)
    pick = (lambda a, b: np.where(right, a[None, :], b[None, :]))  # noqa: E731
    R = pick(rim_right.radius, rim_left.radius)
    cy = pick(rim_right.center_y, rim_left.center_y)
    ex = pick(rim_right.joint[:, 0], -rim_left.joint[:, 0])
    ey = pick(rim_right.joint[:, 1], rim_left.joint[:, 1])
    mx = pick(rim_right.end[:, 0], -rim_left.end[:, 0])
    my = pick(rim_right.end[:, 1], rim_left.end[:, 1])
    # distances to the pieces
    ax_, ay_ = profile.A
    u = np.clip(xa / ax_, 0.0, 1.0)                      # half tip line (0, y_tip) -> A
    dist = np.hypot(xa - u * ax_, y - profile.y_tip - u * (ay_ - profile.y_tip))
    bx, by = profile.B
    cx, cyy = profile.C
    dx, dy = cx - bx, cyy - by
    L2 = dx * dx + dy * dy
    if L2 > 0:
        u = np.clip(((xa - bx) * dx + (y - by) * dy) / L2, 0.0, 1.0)
        dist = np.minimum(dist, np.hypot(xa - bx - u * dx, y - by - u * dy))

    def arc(ox, oy, r, a0, a1, px, py):
        # arc of polar angles between a0 and a1 (a0 < a1, the short way)
        ang = np.arctan2(py - oy, px - ox)
        on = (ang >= a0) & (ang <= a1)
        d_on = np.abs(np.hypot(px - ox, py - oy) - r)
        e0 = np.hypot(px - ox - r * np.cos(a0), py - oy - r * np.sin(a0))
        e1 = np.hypot(px - ox - r * np.cos(a1), py - oy - r * np.sin(a1))
        return np.where(on, d_on, np.minimum(e0, e1))

    oax, oay = profile.Oa
    dist = np.minimum(dist, arc(oax, oay, th.rho_a, th.delta_L, profile.alpha_a, xa, y))
    ofx, ofy = profile.Of
    # concave arc, points Of - rho_f (cos t, sin t): polar angle t + pi, t from delta_L to E
    t_e = np.arctan2(ofy - ey, ofx - ex)
    dist = np.minimum(dist, arc(ofx, ofy, th.rho_f, th.delta_L - math.pi, t_e - math.pi, xa, y))
    # rim arc about (0, cy), from M (smaller polar angle) to E
    a_m = np.arctan2(my - cy, mx)
    a_e = np.arctan2(ey - cy, ex)
    ang = np.arctan2(y - cy, xa)
    on = (ang >= a_m) & (ang <= a_e)
    d_rim = np.where(on, np.abs(np.hypot(xa, y - cy) - R),
                     np.minimum(np.hypot(xa - mx, y - my), np.hypot(xa - ex, y - ey)))
    dist = np.minimum(dist, d_rim)
    # inside: under the tip line and inside the flank (concave arc continued down to E), or
    # under the rim arc; within the cell's span
    inside = inside_side(profile, xa, y, ey, cy, R) & (xa <= mx)
    return np.where(inside, dist, -dist)


BRENT_XTOL = 1e-9          # rad: Brent's tolerance on t inside a refined cell of the contact test


@dataclass
class CoverTest:
    """The contact test of a set of points: ``covered`` (deeper than ``tol`` under another
    tooth position) and each point's cover depth, exact (the Euclidean maximum, as
    :func:`max_depth`) where ``exact`` is set, else a lower bound above ``tol`` (the test
    stopped at the first cover that decided it). :meth:`depth` gives the exact depths of every
    point, computing the missing ones once."""

    kin: Kinematics
    profile: ToothProfile
    points: np.ndarray
    tol: float
    bound: np.ndarray      # exact depth where ``exact``, else a lower bound (> tol)
    exact: np.ndarray      # bool
    covered: np.ndarray    # bool: depth > tol

    def depth(self) -> np.ndarray:
        if not self.exact.all():
            miss = ~self.exact
            d, _ = max_depth(self.kin, self.profile, self.points[miss])
            self.bound = self.bound.copy()
            self.bound[miss] = d
            self.exact = np.ones_like(self.exact)
        return self.bound


def contact_test(kin: Kinematics, profile: ToothProfile, points: np.ndarray,
                 tol: float = COVER_TOL, compiled: bool | None = None) -> CoverTest:
    """Decide for every S2 point whether another tooth position covers it deeper than ``tol``
    (the contact test, docs/theory.md section 4): a point whose scan already finds a cover
    deeper than ``tol`` is decided without refinement (its depth kept as a lower bound), the
    others are refined until their exact depth is known."""
    pts = np.asarray(points, dtype=float)
    depth, _, exact = _search(kin, profile, pts, decide=tol, compiled=compiled)
    return CoverTest(kin=kin, profile=profile, points=pts, tol=tol, bound=depth, exact=exact,
                     covered=depth > tol)


def max_depth(kin: Kinematics, profile: ToothProfile, points: np.ndarray,
              cells: int = 720, chunk: int = 256, iters: int = GOLDEN_ITERATIONS,
              fast: bool = True, compiled: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Deepest penetration of S2 ``points`` into the FS tooth over every pose of one lobe.

    The depth is the Euclidean signed distance to the outline of the tooth's cell, rim
    included (:func:`cell_signed_distance`), positive inside. A scan over ``cells`` poses
    gives it at the cell ends; between two of them it cannot exceed the larger end value by
    more than ``L dt / 2``, with ``L`` a bound on the speed of the point relative to the tooth
    frame (``|psi_t| |p - o2| + |o2_t|``) and ``dt`` the cell. Returns ``(depth, t_at_max)``:
    the largest depth, mm (the true Euclidean maximum, to the tolerance of the search, for
    covers of any depth), and the motion parameter where it occurs.

    ``fast`` (the default) refines the cells best bound first and drops every cell whose bound
    cannot beat the best value found so far, refined values included. Inside a cell the
    compiled kernel (:mod:`gearcad.core.kernels`, used when numba is installed and
    ``compiled`` is not False) runs Brent's method to ``BRENT_XTOL`` and stops early once the
    bracket's Lipschitz bound falls below the best value; the numpy formulation runs a
    golden-section search of ``iters`` steps (a cell of the default scan shrinks to 3e-7 rad,
    where the depth changes by less than 0.3 nm). Two more shortcuts change no result beyond
    rounding:

    * a scan pose where the point lies outside the cell's box (beyond the cell's span or above
      the tip line) gets the distance to the box, which bounds the depth from above, in place
      of the exact distance; the bounds stay bounds, and the best value is taken from exact
      distances only;
    * inside a cell the pose is the cubic Hermite interpolant of the scan poses and their
      derivatives (error ``h^4 max|f''''| / 384``: about 1e-11 mm on a cell of the default
      scan).

    ``fast=False`` is the exhaustive reference: exact distances at every scan pose, and every
    cell whose bound exceeds the best scanned value refined by ``iters`` golden-section steps
    with the exact kinematics.
    """
    pts = np.asarray(points, dtype=float)
    depth, t, _ = _search(kin, profile, pts, cells=cells, chunk=chunk, iters=iters, fast=fast,
                          compiled=compiled)
    return depth, t


def _search(kin, profile, points, cells=720, chunk=256, iters=GOLDEN_ITERATIONS, fast=True,
            decide=None, compiled=None):
    """The contact search behind :func:`max_depth` and :func:`contact_test`: ``(depth, t,
    exact)``; ``decide``: a cover tolerance, at which a point stops (its depth then a lower
    bound, ``exact`` False)."""
    from gearcad.core import kernels
    from gearcad.core.rim import RimArcs, rim_arcs

    grid = _scan_grid(kin, cells)
    pose = kin.pose(grid)
    dt = grid[1] - grid[0]
    rim_r = rim_arcs(kin, profile, pose.phi, ahead=True, pose0=pose)
    rim_l = rim_arcs(kin, profile, pose.phi, ahead=False, pose0=pose)
    speed_o = np.hypot(pose.o2_t[0], pose.o2_t[1])
    n = len(points)
    best = np.empty(n)
    best_t = np.empty(n)
    exact_out = np.ones(n, dtype=bool)
    ker = kernels.compiled() if fast and compiled is not False else None
    if compiled and ker is None:
        raise RuntimeError("the compiled contact test needs numba (pip install numba)")
    if ker is not None:
        if n:
            hp = np.ascontiguousarray(np.stack([grid, pose.psi, pose.psi_t, pose.o2[0],
                                                pose.o2[1], pose.o2_t[0], pose.o2_t[1]]))
            cs = np.ascontiguousarray(np.stack([np.cos(pose.psi), np.sin(pose.psi)]))
            ker._search(np.ascontiguousarray(points), kernels.outline_params(profile), hp, cs,
                        kernels.rim_table(profile, rim_r, rim_l),
                        kernels.rim_table(profile, rim_r, rim_l, mid=True),
                        np.ascontiguousarray(speed_o),
                        -1.0 if decide is None else float(decide), decide is not None,
                        BRENT_XTOL, best, best_t, exact_out)
        return best, best_t, exact_out
    span_r, span_l = rim_r.end[:, 0], -rim_l.end[:, 0]
    for lo in range(0, n, chunk):
        pts = points[lo:lo + chunk]
        q = pose.to_tooth(pts)                                   # (n, cells, 2)
        x, y = q[..., 0], q[..., 1]
        lever = np.hypot(pts[:, None, 0] - pose.o2[0], pts[:, None, 1] - pose.o2[1])
        L = np.abs(pose.psi_t) * lever + speed_o                 # (n, cells)
        Lc = np.maximum(L[:, 1:], L[:, :-1])
        if fast:
            # distance to the cell's box: beyond the span (|x1| > x_M) or above the tip line
            gap_x = np.where(x >= 0, x - span_r, -x - span_l)
            box = np.hypot(np.maximum(gap_x, 0.0), np.maximum(y - profile.y_tip, 0.0))
            near = box <= 2.0 * L.max(axis=1, keepdims=True) * dt
            near[~near.any(axis=1)] = True                       # no near pose: all exact
            i_n, k_n = np.nonzero(near)
            d = -box
            d[i_n, k_n] = cell_signed_distance(profile, x[i_n, k_n][None, :],
                                               y[i_n, k_n][None, :], rim_r.take(k_n),
                                               rim_l.take(k_n))[0]
            exact = np.where(near, d, -np.inf)
        else:
            d = exact = cell_signed_distance(profile, x, y, rim_r, rim_l)
        # max(d_a, d_b), not their mean: the depth drops at once where the point leaves the
        # cell's span, and the larger end bounds it through such a drop; where the point may
        # cross the edge of the span inside the cell, only the far end bounds the near side,
        # so the whole width counts
        w = Lc * dt * 1.05
        if fast:
            ga, gb = gap_x[:, :-1], gap_x[:, 1:]
            half = np.where((ga * gb <= 0) | (np.abs(ga) <= w) | (np.abs(gb) <= w), 1.0, 0.5)
        else:
            half = 0.5
        bound = np.maximum(d[:, 1:], d[:, :-1]) + w * half
        rows = np.arange(len(pts))
        k1 = np.argmax(exact, axis=1)
        b = exact[rows, k1].copy()
        bt = grid[k1].copy()
        ex = np.ones(len(pts), dtype=bool)
        if decide is not None:
            ex = b <= decide                     # decided by the scan: a lower bound
            bound[~ex] = -np.inf

        def avg(r, c):
            return RimArcs(*(0.5 * (getattr(r, f)[c] + getattr(r, f)[c + 1])
                             for f in ("radius", "center_y", "joint", "end", "t_joint")))

        def refine(i_pt, i_cell):
            if not i_pt.size:
                return
            cell_pose = _CellPoses(pose, i_cell, dt) if fast else None
            t_opt, d_opt = _golden_max(kin, profile, pts[i_pt], grid[i_cell], grid[i_cell + 1],
                                       pose.phi[i_cell], avg(rim_r, i_cell), avg(rim_l, i_cell),
                                       iters, cell_pose)
            order = np.lexsort((d_opt, i_pt))
            last = np.r_[np.flatnonzero(np.diff(i_pt[order])), i_pt.size - 1]
            sel = order[last]
            better = d_opt[sel] > b[i_pt[sel]]
            b[i_pt[sel][better]] = d_opt[sel][better]
            bt[i_pt[sel][better]] = t_opt[sel][better]

        if fast:
            # the best-bound cell of each point first, then only the cells that can beat it
            top = np.argmax(bound, axis=1)
            first = np.flatnonzero(bound[rows, top] > b)
            refine(first, top[first])
            bound[first, top[first]] = -np.inf
        refine(*np.nonzero(bound > b[:, None]))
        best[lo:lo + len(pts)] = b
        best_t[lo:lo + len(pts)] = bt
        exact_out[lo:lo + len(pts)] = ex
    return best, best_t, exact_out


class _CellPoses:
    """The orientation ``psi`` and origin ``o2`` of the tooth inside scan cells ``k`` (from
    ``grid[k]`` to ``grid[k + 1]``): cubic Hermite interpolants of the scan poses and their
    derivatives."""

    def __init__(self, pose, k, dt):
        self.a = pose.t[k]
        self.h = dt
        self.psi = (pose.psi[k], pose.psi_t[k] * dt, pose.psi[k + 1], pose.psi_t[k + 1] * dt)
        self.ox = (pose.o2[0, k], pose.o2_t[0, k] * dt, pose.o2[0, k + 1],
                   pose.o2_t[0, k + 1] * dt)
        self.oy = (pose.o2[1, k], pose.o2_t[1, k] * dt, pose.o2[1, k + 1],
                   pose.o2_t[1, k + 1] * dt)

    def __call__(self, t):
        s = (t - self.a) / self.h
        s2 = s * s
        s3 = s2 * s
        w = (2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2)

        def f(c):
            return w[0] * c[0] + w[1] * c[1] + w[2] * c[2] + w[3] * c[3]
        return f(self.psi), f(self.ox), f(self.oy)


def _golden_max(kin, profile, pts, a, b, f_a, rr, rl, iters: int = 30, cell_pose=None):
    """Vectorised golden-section search for the largest depth of point ``pts[i]`` for ``t`` in
    ``[a[i], b[i]]``, one scan cell (``f_a``: the undeformed position at ``a``, the anchor of
    the exact kinematics' integral; ``rr``, ``rl``: the rims across the cell, which move by
    far less than a nanometre within it; ``cell_pose``: a :class:`_CellPoses` of the cells,
    used instead of the kinematics)."""
    anchor = (np.asarray(a, float), np.asarray(f_a, float)) if kin.principle == "exact" else None

    def depth_at(t):
        if cell_pose is not None:
            psi, ox, oy = cell_pose(t)
        else:
            p = kin.pose(t, anchor=anchor)
            psi, ox, oy = p.psi, p.o2[0], p.o2[1]
        c, s = np.cos(psi), np.sin(psi)
        dx, dy = pts[:, 0] - ox, pts[:, 1] - oy
        x, y = dx * c - dy * s, dx * s + dy * c
        return cell_signed_distance(profile, x[None, :], y[None, :], rr, rl)[0]

    invphi = (math.sqrt(5) - 1) / 2
    a = np.asarray(a, float).copy()
    b = np.asarray(b, float).copy()
    c = b - invphi * (b - a)
    d = a + invphi * (b - a)
    fc, fd = depth_at(c), depth_at(d)
    for _ in range(iters):
        left = fc > fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new = np.where(left, b - invphi * (b - a), a + invphi * (b - a))
        f_new = depth_at(new)
        c, d = np.where(left, new, d), np.where(left, c, new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
    return np.where(fc > fd, c, d), np.maximum(fc, fd)
