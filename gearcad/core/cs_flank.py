"""The circular-spline tooth from the conjugate points (docs/theory.md section 5).

The right side of CS tooth space 0 in S2 (the space's axis is ``y2``; CS material lies at
larger ``x2``), from the root circle down to the tip circle:

    root circle  ->  concave arc  ->  [crossing, or a bridge over a tiny gap]  ->  convex arc
                 ->  tip circle

- concave arc: least-squares circle through the contact points of region 1 on the FS convex
  arc (they lie near the CS root);
- convex arc: least-squares circle through the contact points of the lower flank (region 2
  and the region-1 conjugate of the FS concave arc: :func:`gearcad.core.analysis.flank_masks`);
- root circle: clears the largest radius reached by the FS tip corner by ``root_clearance``;
- tip circle: at the lowest contact point of the convex flank (below it the swept boundary is
  traced by the FS tip corner and CS material would be cut), raised where needed so that it
  clears the FS root path (the rim and the flank-rim joint) by at least ``0.02 m``
  (:data:`gearcad.core.analysis.TIP_MARGIN`); or at ``tip_radius`` if given, which must clear
  that path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from gearcad.core.errors import DesignError, SolveError
from gearcad.core.fitting import CircleFit, fit_circle
from gearcad.core.flank_spline import fit_flank_spline
from gearcad.core.geometry2d import (Arc, Line, circle_circle, line_meets_radius, mirror_chain,
                                     nearest_point, rotate_chain)

MAX_ARC_GAP = 1e-2    # mm: default limit on the miss between the two fitted arcs. The arcs
#                       are extrapolated beyond their points into the transition zone, so
#                       they miss by about 1 um on the reference design (the published arcs by
#                       0.87 um, ours by 1.05 um) and by a few um on other ratios; the common
#                       tangent bridges that G1. What matters is the flank's distance from
#                       the exact conjugate (``flank_deviation``), reported and warned about.
FLANK_DEVIATION_WARN = 1e-3  # mm


@dataclass(frozen=True)
class CSFlank:
    """The fitted CS flank (right side of tooth space 0), S2 frame, mm."""

    concave: CircleFit
    convex: CircleFit | None
    root_radius: float
    tip_radius: float
    fs_tip_path_radius: float     # largest radius reached by the FS tip corner
    fs_root_path_radius: float    # largest radius reached by the FS root (rim and joint E)
    p_root: tuple[float, float]   # concave arc meets the root circle
    p_concave_end: tuple[float, float]
    p_convex_start: tuple[float, float]
    p_tip: tuple[float, float]    # convex (or concave) arc meets the tip circle
    gap: float                    # 0 where the arcs cross; else their miss distance, mm
    gap_kind: str                 # "crossing" | "common tangent" | "single arc"
    exact_points: np.ndarray      # contact points ordered from the root circle to the tip circle
    z2: int
    notes: tuple = ()             # what the construction had to decide (shown as warnings)
    #: per exact point, which FS tooth segment and conjugate branch it comes from (an integer
    #: code; consecutive points with different codes straddle a curvature jump of the flank)
    exact_origin: np.ndarray | None = None

    @cached_property
    def flank_deviation(self) -> float:
        """Largest distance of the exact contact points from the flank as built, mm: the chain
        of :meth:`flank_chain` (the concave arc, the bridge where there is one, the convex arc,
        each between its end points), not the full fitted circles. The meshing verdict's
        default tolerance."""
        return float(np.max(np.min([p.distance(self.exact_points) for p in self.flank_chain()],
                                   axis=0)))

    @cached_property
    def _spline_fit(self):
        return fit_flank_spline(self)

    @property
    def spline(self):
        """The exact-spline flank (:mod:`gearcad.core.flank_spline`), root circle -> tip
        circle, the flank that ``circular_spline.exact_spline = true`` builds."""
        return self._spline_fit[0]

    @property
    def spline_deviation(self) -> float:
        """Largest distance of the exact contact points from :attr:`spline`, mm."""
        return self._spline_fit[1]

    @property
    def warnings(self) -> list[str]:
        out = list(self.notes)
        dev = self.flank_deviation
        if dev > FLANK_DEVIATION_WARN:
            out.append(f"the fitted CS flank is {dev * 1e3:.2f} um from the exact conjugate "
                       f"(over {FLANK_DEVIATION_WARN * 1e3:.0f} um): consider "
                       f"circular_spline.exact_spline = true (CS flanks as splines through the "
                       f"exact conjugate points)")
        for name, fit in (("concave", self.concave), ("convex", self.convex)):
            if fit is not None and fit.n_points < 10:
                out.append(f"the CS {name} arc is fitted to only {fit.n_points} contact points")
            if fit is not None and fit.ill_conditioned:
                out.append(f"the CS {name} arc fit is ill-conditioned (cond {fit.cond:.0f})")
        return out

    @property
    def tooth_space_angle(self) -> float:
        return 2 * math.pi / self.z2

    def flank_chain(self) -> list:
        """Right flank from the root circle down to the tip circle, exact primitives in S2."""
        out = [Arc(self.concave.center, self.concave.radius, self.p_root, self.p_concave_end)]
        if self.convex is not None:
            if self.gap > 0:
                out.append(Line(self.p_concave_end, self.p_convex_start))
            if self.p_convex_start != self.p_tip:
                out.append(Arc(self.convex.center, self.convex.radius, self.p_convex_start,
                               self.p_tip))
        return out

    def space_chain(self, exact_spline: bool = False) -> list:
        """One CS pitch as a chain in S2: left flank (tip -> root), root circle arc, right flank
        (root -> tip), tip circle arc to the left flank of the next space. Rotating it by
        ``k * 2 pi / z2`` for k = 0 .. z2-1 gives the closed inner outline of the ring. The
        flanks are the fitted chain, or with ``exact_spline`` the :attr:`spline`. The one
        construction of the tooth space: the solid (:mod:`gearcad.solids.outline`) and the
        checks both take it from here."""
        right = [self.spline] if exact_spline else self.flank_chain()
        left = mirror_chain(right)
        root = Arc((0.0, 0.0), self.root_radius, left[-1].end, right[0].start)
        nxt = rotate_chain(left, self.tooth_space_angle)[0].start
        tip = Arc((0.0, 0.0), self.tip_radius, right[-1].end, nxt)
        return left + [root] + right + [tip]

    def as_dict(self) -> dict:
        d = {"concave": self.concave.as_dict(),
             "convex": self.convex.as_dict() if self.convex is not None else None,
             "root_radius": self.root_radius, "tip_radius": self.tip_radius,
             "fs_tip_path_radius": self.fs_tip_path_radius,
             "fs_root_path_radius": self.fs_root_path_radius,
             "p_root": list(self.p_root), "p_concave_end": list(self.p_concave_end),
             "p_convex_start": list(self.p_convex_start), "p_tip": list(self.p_tip),
             "arc_gap": self.gap, "arc_gap_kind": self.gap_kind,
             "flank_deviation": self.flank_deviation, "warnings": self.warnings}
        return d


def _arc_meets_radius(fit: CircleFit, radius: float, near, what: str):
    p = nearest_point(circle_circle((0.0, 0.0), radius, fit.center, fit.radius), near)
    if p is None:
        raise SolveError(f"{what}: the fitted arc (centre {fit.center}, radius {fit.radius:.5f})"
                         f" never reaches radius {radius:.5f} mm")
    return p


def _joinable(c1: CircleFit, c2: CircleFit) -> bool:
    """Whether two fitted circles cross or have a common internal tangent (the two ways the
    flank turns from the concave to the convex arc); neither when one holds the other."""
    d = float(np.hypot(*(np.asarray(c2.center) - np.asarray(c1.center))))
    return d >= abs(c1.radius - c2.radius)


def _internal_tangent(c1: CircleFit, c2: CircleFit, near):
    """Bridge two disjoint circles by a common internal tangent: the flank turns from concave to
    convex through a short straight piece, G1 at both ends, as the conjugate of the FS tangent
    BC does. Of the two internal tangents the one that runs down the flank (from the larger
    radius on arc 1 to the smaller on arc 2) is taken. Returns (end of arc 1, start of arc 2,
    miss distance)."""
    a, b = np.asarray(c1.center), np.asarray(c2.center)
    d = float(np.hypot(*(b - a)))
    e = (b - a) / d
    ep = np.array([-e[1], e[0]])
    cb = (c1.radius + c2.radius) / d
    sb = math.sqrt(max(1 - cb * cb, 0.0))
    best = None
    for sign in (1.0, -1.0):
        n = cb * e + sign * sb * ep
        t1 = a + c1.radius * n
        t2 = b - c2.radius * n
        score = -(float(np.hypot(*t1)) - float(np.hypot(*t2)))
        if best is None or score < best[0]:
            best = (score, t1, t2)
    return best[1], best[2], d - (c1.radius + c2.radius)


def build_cs_flank(concave_pts, convex_pts, exact_pts, root_radius, tip_radius,
                   fs_tip_path_radius, fs_root_path_radius, z2,
                   max_gap: float = MAX_ARC_GAP, exact_origin=None) -> CSFlank:
    concave = fit_circle(concave_pts, "CS concave flank")
    convex = fit_circle(convex_pts, "CS convex flank") if len(convex_pts) >= 3 else None
    notes = []
    if convex is not None and not _joinable(concave, convex):
        notes.append(f"the CS convex arc fit (radius {convex.radius:.3f} mm, "
                     f"{convex.n_points} points) neither crosses the concave arc nor can be "
                     f"bridged to it: the concave arc runs on to the tip circle")
        convex = None
    if tip_radius <= fs_root_path_radius:
        raise DesignError(f"circular_spline.tip_radius = {tip_radius:.5f}: must clear the FS root "
                          f"path (radius {fs_root_path_radius:.5f} mm)")
    top = concave_pts[np.argmax(np.hypot(concave_pts[:, 0], concave_pts[:, 1]))]
    p_root = _arc_meets_radius(concave, root_radius, top, "CS concave flank at the root circle")
    if convex is None:
        bottom = concave_pts[np.argmin(np.hypot(concave_pts[:, 0], concave_pts[:, 1]))]
        p_tip = _arc_meets_radius(concave, tip_radius, bottom, "CS concave flank at the tip circle")
        p_end = p_start = p_tip
        gap, kind = 0.0, "single arc"
    else:
        low_cc = concave_pts[np.argmin(np.hypot(*concave_pts.T))]
        high_cv = convex_pts[np.argmax(np.hypot(*convex_pts.T))]
        mid = 0.5 * (low_cc + high_cv)
        cross = nearest_point(circle_circle(concave.center, concave.radius, convex.center,
                                       convex.radius), mid)
        if cross is not None and abs(np.hypot(*cross) - np.hypot(*mid)) < 0.2:
            p_end = p_start = cross
            gap, kind = 0.0, "crossing"
        else:
            p_end, p_start, gap = _internal_tangent(concave, convex, mid)
            kind = "common tangent"
            if gap > max_gap:
                raise SolveError(f"CS flank: the fitted concave and convex arcs miss each other by"
                                 f" {gap * 1e3:.3f} um ({gap:.6g} mm), limit "
                                 f"circular_spline.max_arc_gap = {max_gap:g} mm")
        bottom = convex_pts[np.argmin(np.hypot(*convex_pts.T))]
        if float(np.hypot(*p_start)) <= tip_radius:
            # the convex arc would start below the tip circle (the flank would fold back up):
            # the bridge (or the concave arc) runs on to the tip circle and the convex arc
            # has no part on the flank
            if kind == "crossing":
                p_tip = _arc_meets_radius(concave, tip_radius, bottom,
                                          "CS concave flank at the tip circle")
                p_end = p_tip
            else:
                p_tip = line_meets_radius(p_end, p_start, tip_radius)
                kind = "common tangent to the tip circle"
            p_start = p_tip
        else:
            p_tip = _arc_meets_radius(convex, tip_radius, bottom,
                                      "CS convex flank at the tip circle")
    tp = lambda v: (float(v[0]), float(v[1]))  # noqa: E731
    order = np.argsort(-np.hypot(exact_pts[:, 0], exact_pts[:, 1]))
    return CSFlank(concave=concave, convex=convex, root_radius=float(root_radius),
                   tip_radius=float(tip_radius), fs_tip_path_radius=float(fs_tip_path_radius),
                   fs_root_path_radius=float(fs_root_path_radius), p_root=tp(p_root),
                   p_concave_end=tp(p_end), p_convex_start=tp(p_start), p_tip=tp(p_tip),
                   gap=gap, gap_kind=kind, exact_points=exact_pts[order], z2=z2,
                   notes=tuple(notes),
                   exact_origin=None if exact_origin is None else np.asarray(exact_origin)[order])
