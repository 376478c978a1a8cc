"""The exact-spline CS flank: one clamped B-spline fitted to the exact conjugate points.

A spline that *interpolates* every conjugate point carries one knot per point: hundreds of
poles per flank, a STEP file of many megabytes and a tessellation with thousands of nodes per
edge. The conjugate flank is smooth between a few known places, so a least-squares B-spline
with a few spans follows it to about a nanometre. :func:`fit_flank_spline` starts with one span
per piece between the breakpoints (a C1 knot where the contact passes from one FS segment to
the next, a corner where it passes to another conjugate branch at an angle) and splits the
worst span until the exact points lie within the aim. Beyond the first and the last contact
point the flank continues along their osculating circle onto the root and the tip circle, where
the end poles are held (no FS point reaches there). The same curve, poles and knots, becomes
the solid's edge (:mod:`gearcad.solids.kernel`), so the deviation measured here is the part's.
docs/theory.md, "The exact-spline flank", has the reasons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.interpolate import BSpline

from gearcad.core.geometry2d import (_mirror, _rot, circle_circle, line_meets_radius,
                                     nearest_point)

#: mm: the largest distance of the exact conjugate points from the fitted spline that the fit
#: aims at (far below the fitted arcs' deviation, a few tenths of a micrometre)
SPLINE_AIM = 2e-6
DEGREE = 5


@dataclass(frozen=True)
class FlankSpline:
    """A planar clamped B-spline: ``knots`` (full vector, end knots repeated degree + 1
    times), ``poles`` (n x 2, mm), on the parameter interval [0, 1]."""

    knots: tuple
    poles: tuple
    degree: int

    kind = "spline"

    @cached_property
    def _curve(self) -> BSpline:
        return BSpline(np.asarray(self.knots), np.asarray(self.poles), self.degree)

    @property
    def start(self):
        return tuple(self.poles[0])

    @property
    def end(self):
        return tuple(self.poles[-1])

    def point(self, u, nu: int = 0) -> np.ndarray:
        return self._curve(np.asarray(u, float), nu)

    def _unit(self, d):
        d = np.asarray(d, float)
        return d / np.hypot(*d)

    def tangent_at_start(self):
        return self._unit(self.point(0.0, 1))

    def tangent_at_end(self):
        return self._unit(self.point(1.0, 1))

    def rotated(self, angle):
        return FlankSpline(self.knots, tuple(_rot(p, angle) for p in self.poles), self.degree)

    def mirrored(self):
        return FlankSpline(self.knots, tuple(_mirror(p) for p in self.poles), self.degree)

    def reversed(self):
        k = np.asarray(self.knots)
        return FlankSpline(tuple(float(x) for x in (1.0 - k[::-1])),
                           tuple(reversed(self.poles)), self.degree)

    def length(self) -> float:
        u, w = _gauss(self.knots)
        return float(np.sum(w * np.hypot(*self.point(u, 1).T)))

    def area_term(self) -> float:
        """``1/2 int (x dy - y dx)`` along the curve (Green's theorem), exact for the
        polynomial spans by Gauss-Legendre quadrature."""
        u, w = _gauss(self.knots, 2 * self.degree)
        p, d = self.point(u), self.point(u, 1)
        return float(0.5 * np.sum(w * (p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0])))

    def project(self, pts, u0=None) -> tuple[np.ndarray, np.ndarray]:
        """Foot parameters and distances of ``pts`` (m x 2) on the curve: Newton on
        ``(C(u) - p) . C'(u) = 0`` from ``u0`` (default: the nearest of a dense sampling),
        clamped to [0, 1]."""
        pts = np.asarray(pts, float)
        if u0 is None:
            us = np.linspace(0.0, 1.0, 4001)
            cs = self.point(us)
            from scipy.spatial import cKDTree
            u = us[cKDTree(cs).query(pts)[1]]
        else:
            u = np.asarray(u0, float).copy()
        for _ in range(20):
            c, d1, d2 = self.point(u), self.point(u, 1), self.point(u, 2)
            r = c - pts
            f = np.sum(r * d1, axis=1)
            fp = np.sum(d1 * d1, axis=1) + np.sum(r * d2, axis=1)
            step = f / np.where(np.abs(fp) > 1e-300, fp, 1e-300)
            u = np.clip(u - step, 0.0, 1.0)
            if np.max(np.abs(step)) < 1e-15:
                break
        return u, np.hypot(*(self.point(u) - pts).T)

    def distance(self, pts) -> np.ndarray:
        return self.project(pts)[1]


def _gauss(knots, order: int = 8):
    """Gauss-Legendre nodes and weights over every non-empty knot span of [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(max(order, 2))
    brk = np.unique(np.asarray(knots, float))
    a, b = brk[:-1], brk[1:]
    u = (0.5 * (b - a)[:, None] * (x[None, :] + 1) + a[:, None]).ravel()
    ww = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    return u, ww


#: mm: consecutive contact points farther apart than this (and than four times their median
#: spacing) leave a gap in the contact (between two conjugate branches); the curve bridges it
GAP = 4e-3
#: rad: where the flank passes from one conjugate branch to another the two may cross at an
#: angle; above this the curve gets a corner there (a C0 knot) instead of a C1 joint
CORNER = 1e-3
#: weight of a corner point (two branches' intersection) in the least squares
CORNER_WEIGHT = 1e3


@dataclass(frozen=True)
class FitPoints:
    """What the flank spline follows, root circle -> tip circle (see the module docstring)."""

    xy: np.ndarray        # m x 2, mm
    u: np.ndarray         # chord-length parameters on [0, 1]
    exact: np.ndarray     # True at contact points (the deviation is measured there)
    weight: np.ndarray    # least-squares weights (corner points weigh more)
    knots: tuple          # breakpoints as (u, multiplicity)


def flank_fit_points(cs, spacing: float = 2e-3) -> FitPoints:
    """The contact points from the root circle to the tip circle, continued beyond the first
    and the last along their osculating circles onto the root and the tip circle (no FS point
    reaches there), with the breakpoints of the flank: a C1 joint where the contact passes
    from one FS segment to the next within a branch (the FS profile is only G1 where its
    arcs meet, so the flank's curvature jumps), and a corner, through the two branches'
    intersection, where it passes to another branch at an angle."""
    ex = np.asarray(cs.exact_points, float)
    origin = (np.zeros(len(ex), int) if cs.exact_origin is None
              else np.asarray(cs.exact_origin, int))
    r = np.hypot(ex[:, 0], ex[:, 1])
    keep = (r <= cs.root_radius) & (r >= cs.tip_radius - 1e-12)
    ex = ex[keep]
    origin = _merge_short_runs(origin[keep], ex)
    pts, exact, weight, marks = [], [], [], []      # marks: (index in pts, multiplicity)
    head = _extend(ex[::-1], cs.root_radius, spacing)[::-1]   # root circle -> ex[0]
    pts.extend(head[:-1])
    exact.extend([False] * (len(head) - 1))
    weight.extend([1.0] * (len(head) - 1))
    for i, q in enumerate(ex):
        if i and origin[i] != origin[i - 1]:
            corner = None
            if origin[i] // 10 != origin[i - 1] // 10:
                corner = _corner(ex, i)
            if corner is not None:
                marks.append((len(pts), DEGREE, corner[1]))
                pts.append(corner[0])
                exact.append(False)
                weight.append(CORNER_WEIGHT)
            else:
                marks.append((len(pts) - 0.5, DEGREE - 1, 0.0))
        pts.append(q)
        exact.append(True)
        weight.append(1.0)
    tail = _extend(ex, cs.tip_radius, spacing)[1:]
    pts.extend(tail)
    exact.extend([False] * len(tail))
    weight.extend([1.0] * len(tail))
    xy = np.asarray(pts)
    u = _chord_params(xy)
    idx = np.arange(len(u))
    knots = tuple((float(np.interp(m, idx, u)), k) for m, k in _prune(marks, len(xy)))
    return FitPoints(xy, u, np.asarray(exact), np.asarray(weight), knots)


def _prune(marks: list, n: int) -> list:
    """Breakpoints ``(index, multiplicity, kink)`` that leave every piece at least
    :data:`MIN_PIECE` points (a piece between two breakpoints with fewer cannot hold its
    poles, and the least-squares curve would swing there); of two too close together the
    sharper stays."""
    kept: list = []
    for m in marks:
        start = kept[-1][0] if kept else 0
        if m[0] - start >= MIN_PIECE:
            kept.append(m)
        elif kept and m[2] > kept[-1][2]:
            prev = kept[-2][0] if len(kept) > 1 else 0
            if m[0] - prev >= MIN_PIECE:
                kept[-1] = m
    while kept and n - kept[-1][0] < MIN_PIECE:
        kept.pop()
    return [(i, k) for i, k, _ in kept]


def _merge_short_runs(origin: np.ndarray, ex: np.ndarray) -> np.ndarray:
    """Runs of fewer than :data:`MIN_RUN` points of one origin that span less than two
    median spacings take the origin of the run before them (where two branches cross, their
    points alternate within a few nanometres: not a piece of their own)."""
    out = origin.copy()
    step = float(np.median(np.hypot(*np.diff(ex, axis=0).T))) if len(ex) > 1 else 0.0
    i, n = 0, len(out)
    while i < n:
        j = i
        while j < n and origin[j] == origin[i]:
            j += 1
        if i and j - i < MIN_RUN and math.dist(ex[i - 1], ex[j - 1]) < 2 * step:
            out[i:j] = out[i - 1]
        i = j
    return out


def _corner(ex: np.ndarray, i: int):
    """The intersection of the two branches that meet between contact points i-1 and i (each
    continued along its chord over about a micrometre, or its two last points where they are
    sparser) and the angle between them, if they meet there at more than :data:`CORNER` rad
    near those points; else None."""
    if i < 2 or i + 2 > len(ex):
        return None

    def back(j, sign):          # the point about 1 um from ex[j] into its own branch
        k = j
        while 0 <= k + sign < len(ex) and math.dist(ex[k], ex[j]) < 1e-3 and abs(k - j) < 8:
            k += sign
        return ex[k]

    a1, b0 = ex[i - 1], ex[i]
    a0, b1 = back(i - 1, -1), back(i, +1)
    ta, tb = a1 - a0, b1 - b0
    ta, tb = ta / np.hypot(*ta), tb / np.hypot(*tb)
    sin = float(ta[0] * tb[1] - ta[1] * tb[0])
    if abs(sin) < CORNER:
        return None
    # a1 + s ta = b0 + t tb
    d = b0 - a1
    s_ = float(d[0] * tb[1] - d[1] * tb[0]) / sin
    t_ = float(d[0] * ta[1] - d[1] * ta[0]) / sin
    span = math.dist(a1, b0)
    if not (-0.5 * span <= s_ <= 1.5 * span and -1.5 * span <= t_ <= 0.5 * span):
        return None
    return a1 + s_ * ta, abs(math.asin(max(-1.0, min(1.0, sin))))


def _extend(ex: np.ndarray, radius: float, spacing: float) -> np.ndarray:
    """From the last point of ``ex`` on to the circle of ``radius`` along the osculating
    circle of the last ~5 um of points (a line where they are straight); the first point
    returned is that last point, the last lies on the circle exactly."""
    last = ex[-1]
    if abs(math.hypot(*last) - radius) <= 1e-9 or len(ex) < 3:
        return last[None, :]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ex[::-1], axis=0).T))])
    j = min(int(np.searchsorted(s, 5e-3)), len(ex) - 1)
    a, b, c = ex[-1], ex[-1 - max(j // 2, 1)], ex[-1 - max(j, 2)]
    centre = _circumcentre(a, b, c)
    end = None
    if centre is not None:
        rad = math.dist(centre, a)
        end = nearest_point(circle_circle((0.0, 0.0), radius, centre, rad), a)
    if end is None:                # straight, or the circle turns away first: a line
        end = line_meets_radius(b, a, radius)
        n = max(2, int(math.ceil(math.dist(a, end) / spacing)) + 1)
        out = a + np.linspace(0.0, 1.0, n)[:, None] * (end - a)
    else:
        t0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
        t1 = math.atan2(end[1] - centre[1], end[0] - centre[0])
        dt = math.remainder(t1 - t0, 2 * math.pi)
        n = max(2, int(math.ceil(abs(dt) * rad / spacing)) + 1)
        ang = t0 + dt * np.linspace(0.0, 1.0, n)
        out = centre + rad * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    out[0] = a
    out[-1] *= radius / math.hypot(*out[-1])
    return out


def _circumcentre(a, b, c):
    """Centre of the circle through three points; None when they are (nearly) collinear."""
    a, b, c = (np.asarray(v, float) for v in (a, b, c))
    d = 2 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    span = max(math.dist(a, b), math.dist(a, c)) ** 2
    if abs(d) < 1e-9 * span:
        return None
    ba, ca = b - a, c - a
    ux = ((c[1] - a[1]) * (ba @ ba) - (b[1] - a[1]) * (ca @ ca)) / d
    uy = ((b[0] - a[0]) * (ca @ ca) - (c[0] - a[0]) * (ba @ ba)) / d
    return a + np.array([ux, uy])


def _chord_params(p: np.ndarray) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    return s / s[-1]


#: a run of fewer points of one origin is not a piece of its own (it joins its neighbour)
MIN_RUN = 6
#: the fewest fit points between two breakpoints
MIN_PIECE = 2 * DEGREE + 2


def _knots(marks: tuple, inner: list, k: int) -> np.ndarray:
    """Clamped knots on [0, 1]: every breakpoint ``(u, multiplicity)`` of ``marks``, and the
    simple knots ``inner`` between them."""
    rep = [u for u, m in marks for _ in range(m)]
    return np.concatenate([np.zeros(k + 1), np.sort(np.concatenate([rep, inner])),
                           np.ones(k + 1)])


def _lsq(p: np.ndarray, u: np.ndarray, t: np.ndarray, k: int, w: np.ndarray
         ) -> FlankSpline:
    """Weighted least squares with the two end poles held at the two end points."""
    a = BSpline.design_matrix(u, t, k).toarray()
    rhs = p - np.outer(a[:, 0], p[0]) - np.outer(a[:, -1], p[-1])
    mid, *_ = np.linalg.lstsq(a[:, 1:-1] * w[:, None], rhs * w[:, None], rcond=None)
    poles = np.vstack([p[0], mid, p[-1]])
    return FlankSpline(tuple(float(x) for x in t), tuple(map(tuple, poles)), k)


#: the fewest fit points every knot span must hold (more spans than the points support
#: let the least-squares curve swing between them)
MIN_POINTS_PER_SPAN = 4
#: the most poles a flank spline gets (the aim is usually met with 20 to 50)
MAX_POLES = 240


def deviations(sp: FlankSpline, fp: FitPoints) -> tuple[np.ndarray, np.ndarray]:
    """Distances of the curve from the contact points, and the parameters where they are
    measured: at the points (their feet on the curve), and midway between consecutive contact
    points closer than :data:`GAP` (the curve there from their chord, which lies within a
    nanometre of the flank at that spacing), so that a swing between the points counts as
    well."""
    p, u, exact = fp.xy, fp.u, fp.exact
    d_pts = sp.project(p[exact], u[exact])[1]
    step = np.hypot(*np.diff(p, axis=0).T)
    i = np.flatnonzero(exact[:-1] & exact[1:] & (step <= GAP))
    a, b = p[i], p[i + 1]
    um = 0.5 * (u[i] + u[i + 1])
    m = sp.point(um)
    ab = b - a
    w = np.clip(np.sum((m - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300),
                0.0, 1.0)
    d_mid = np.hypot(*(a + w[:, None] * ab - m).T)
    return np.concatenate([d_pts, d_mid]), np.concatenate([u[exact], um])


def fit_flank_spline(cs, aim: float = SPLINE_AIM, degree: int = DEGREE
                     ) -> tuple[FlankSpline, float]:
    """A least-squares B-spline through the flank (:func:`flank_fit_points`), refined until
    the contact points lie within ``aim`` mm of it (:func:`deviations`): one span per piece
    between the breakpoints to start with, then the span holding the worst deviation is split
    at the median parameter of its points, as long as each half keeps
    :data:`MIN_POINTS_PER_SPAN` points. Returns the spline and its deviation (the best
    reached if the aim cannot be met)."""
    fp = flank_fit_points(cs)
    u = fp.u
    inner: list = []
    stuck: set = set()
    best = None
    while True:
        t = _knots(fp.knots, inner, degree)
        sp = _lsq(fp.xy, u, t, degree, fp.weight)
        dev, at = deviations(sp, fp)
        worst = float(dev.max(initial=0.0))
        if best is None or worst < best[1]:
            best = (sp, worst)
        if worst <= aim or len(t) - degree - 1 >= MAX_POLES:
            break
        edges = np.unique(t)
        split = None
        for j in np.argsort(-dev):
            if dev[j] <= aim:
                break
            span = int(np.clip(np.searchsorted(edges, at[j], side="right") - 1, 0,
                               len(edges) - 2))
            if span in stuck:
                continue
            lo, hi = edges[span], edges[span + 1]
            mine = u[(u >= lo) & (u < hi)]
            mid = float(np.median(mine)) if len(mine) else 0.5 * (lo + hi)
            if (np.sum(mine < mid) >= MIN_POINTS_PER_SPAN
                    and np.sum(mine >= mid) >= MIN_POINTS_PER_SPAN):
                split = mid
                break
            stuck.add(span)
        if split is None:
            break
        inner.append(split)
        # span indices move when a knot is added
        stuck = {s if edges[s] < split else s + 1 for s in stuck}
    return best
