"""Exact 2D primitives: circular arcs and line segments, and closed chains of them.

The FS tooth, the CS tooth space and the ring outlines are chains of these primitives; the
solid layer turns them into build123d edges, the DXF export into ARC and LINE entities, the
2D checks take closed-form distances from them. Every arc here is the *minor* arc from
``start`` to ``end`` (less than half a turn), so ``start``, ``end`` and ``mid`` fix it.
Rotations are clockwise by ``angle`` (the angle convention of docs/theory.md section 3: a point at
polar angle ``g`` is ``(rho sin g, rho cos g)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Point = tuple[float, float]


# ---------------------------------------------------------------------------------------------
# the one rotation, frame change and point distances every layer uses (scalars or arrays)


def rotate(x, y, angle):
    """Points (or vectors) ``(x, y)`` turned clockwise by ``angle`` (the convention of
    docs/theory.md section 3); scalars or arrays that broadcast."""
    c, s = np.cos(angle), np.sin(angle)
    return x * c + y * s, -x * s + y * c


def s1_to_s2(x1, y1, psi, ox, oy):
    """Tooth frame S1 -> CS frame S2: S1 is turned clockwise by ``psi`` and its origin sits at
    ``(ox, oy)`` (:class:`gearcad.core.kinematics.Pose`)."""
    x, y = rotate(x1, y1, psi)
    return x + ox, y + oy


def s2_to_s1(x2, y2, psi, ox, oy):
    """CS frame S2 -> tooth frame S1, the inverse of :func:`s1_to_s2`."""
    return rotate(x2 - ox, y2 - oy, -psi)


def cross(ax, ay, bx, by):
    """z component of the cross product of ``(ax, ay)`` and ``(bx, by)``."""
    return ax * by - ay * bx


def segment_distance(px, py, a, b):
    """Unsigned distance of points ``(px, py)`` from the segment ``a -> b`` (a point when
    ``a == b``)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    L2 = dx * dx + dy * dy
    u = np.clip(((px - a[0]) * dx + (py - a[1]) * dy) / L2, 0.0, 1.0) if L2 > 0 else 0.0
    return np.hypot(px - a[0] - u * dx, py - a[1] - u * dy)


def arc_distance(px, py, cx, cy, r, start_dir, end_dir, sweep_sign):
    """Unsigned distance of points ``(px, py)`` from a minor arc about ``(cx, cy)`` of radius
    ``r`` running from ``centre + start_dir`` to ``centre + end_dir`` (the directions are the
    radius vectors of the end points, ``(..., 2)``), counter-clockwise for ``sweep_sign`` +1,
    clockwise for -1. Closed form, no arctangent: a point is abreast of the arc where its
    radius vector lies between the two end radii."""
    vx, vy = px - cx, py - cy
    sx, sy = start_dir[..., 0], start_dir[..., 1]
    ex, ey = end_dir[..., 0], end_dir[..., 1]
    on = (sweep_sign * cross(sx, sy, vx, vy) >= 0) & (sweep_sign * cross(vx, vy, ex, ey) >= 0)
    radial = np.abs(np.hypot(vx, vy) - r)
    ends = np.minimum(np.hypot(vx - sx, vy - sy), np.hypot(vx - ex, vy - ey))
    return np.where(on, radial, ends)


def circle_circle(c1, r1, c2, r2):
    """Intersections of two circles (0 or 2 points)."""
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d = float(np.hypot(*(c2 - c1)))
    if d == 0 or d > r1 + r2 or d < abs(r1 - r2):
        return []
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    u = (c2 - c1) / d
    base = c1 + a * u
    perp = np.array([-u[1], u[0]])
    return [base + h * perp, base - h * perp]


def nearest_point(points, target):
    target = np.asarray(target, float)
    if not points:
        return None
    return min(points, key=lambda p: float(np.hypot(*(p - target))))


def line_meets_radius(a, b, radius):
    """The point of the line a -> b (extended) at ``radius`` from the origin, nearest b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    # |a + u d| = radius
    A, B, C = float(d @ d), 2 * float(a @ d), float(a @ a) - radius * radius
    disc = math.sqrt(max(B * B - 4 * A * C, 0.0))
    us = [(-B - disc) / (2 * A), (-B + disc) / (2 * A)]
    u = min(us, key=lambda v: abs(v - 1.0))
    return a + u * d


def _rot(p, angle: float) -> Point:
    x, y = rotate(float(p[0]), float(p[1]), angle)
    return (float(x), float(y))


def _move(p, dx: float, dy: float) -> Point:
    return (p[0] + dx, p[1] + dy)


def _mirror(p) -> Point:
    return (-p[0], p[1])


@dataclass(frozen=True)
class Line:
    start: Point
    end: Point

    kind = "line"

    @property
    def length(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    def tangent_at_start(self) -> np.ndarray:
        d = np.subtract(self.end, self.start)
        return d / np.hypot(*d)

    tangent_at_end = tangent_at_start

    def reversed(self) -> "Line":
        return Line(self.end, self.start)

    def rotated(self, angle: float) -> "Line":
        return Line(_rot(self.start, angle), _rot(self.end, angle))

    def translated(self, dx: float, dy: float) -> "Line":
        return Line(_move(self.start, dx, dy), _move(self.end, dx, dy))

    def mirrored(self) -> "Line":
        return Line(_mirror(self.start), _mirror(self.end))

    def points(self, chord_tol: float = 1e-4, min_points: int = 2) -> np.ndarray:
        n = max(min_points, 2)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return (1 - t) * np.asarray(self.start) + t * np.asarray(self.end)

    def distance(self, pts) -> np.ndarray:
        """Unsigned distance of points (N, 2) from the segment."""
        pts = np.asarray(pts, dtype=float)
        return segment_distance(pts[:, 0], pts[:, 1], self.start, self.end)


@dataclass(frozen=True)
class Arc:
    center: Point
    radius: float
    start: Point
    end: Point

    kind = "arc"

    def _angles(self) -> tuple[float, float]:
        a0 = math.atan2(self.start[1] - self.center[1], self.start[0] - self.center[0])
        a1 = math.atan2(self.end[1] - self.center[1], self.end[0] - self.center[0])
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        return a0, da

    @property
    def sweep(self) -> float:
        """Signed sweep angle from start to end (counter-clockwise positive), rad."""
        return self._angles()[1]

    @property
    def mid(self) -> Point:
        a0, da = self._angles()
        a = a0 + 0.5 * da
        return (self.center[0] + self.radius * math.cos(a),
                self.center[1] + self.radius * math.sin(a))

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def _tangent(self, p) -> np.ndarray:
        r = np.subtract(p, self.center)
        t = np.array([-r[1], r[0]]) / np.hypot(*r)
        return t if self.sweep >= 0 else -t

    def tangent_at_start(self) -> np.ndarray:
        return self._tangent(self.start)

    def tangent_at_end(self) -> np.ndarray:
        return self._tangent(self.end)

    def reversed(self) -> "Arc":
        return Arc(self.center, self.radius, self.end, self.start)

    def rotated(self, angle: float) -> "Arc":
        return Arc(_rot(self.center, angle), self.radius, _rot(self.start, angle),
                   _rot(self.end, angle))

    def translated(self, dx: float, dy: float) -> "Arc":
        return Arc(_move(self.center, dx, dy), self.radius, _move(self.start, dx, dy),
                   _move(self.end, dx, dy))

    def mirrored(self) -> "Arc":
        return Arc(_mirror(self.center), self.radius, _mirror(self.start), _mirror(self.end))

    def points(self, chord_tol: float = 1e-4, min_points: int = 2) -> np.ndarray:
        """Points along the arc with a chord deviation below ``chord_tol`` (mm)."""
        a0, da = self._angles()
        step = 2 * math.acos(max(-1.0, 1 - chord_tol / self.radius))
        n = max(min_points, int(math.ceil(abs(da) / step)) + 1)
        a = a0 + np.linspace(0.0, da, n)
        return np.column_stack([self.center[0] + self.radius * np.cos(a),
                                self.center[1] + self.radius * np.sin(a)])

    def distance(self, pts) -> np.ndarray:
        """Unsigned distance of points (N, 2) from the arc (closed form)."""
        pts = np.asarray(pts, dtype=float)
        c = np.asarray(self.center)
        return arc_distance(pts[:, 0], pts[:, 1], c[0], c[1], self.radius,
                            np.subtract(self.start, c), np.subtract(self.end, c),
                            1.0 if self.sweep >= 0 else -1.0)


Primitive = Line | Arc


def chain_gaps(chain: list[Primitive], closed: bool = True) -> tuple[float, float]:
    """Largest endpoint gap (mm) and largest tangent kink (rad) along a chain."""
    gap = 0.0
    kink = 0.0
    n = len(chain)
    for i in range(n if closed else n - 1):
        a, b = chain[i], chain[(i + 1) % n]
        gap = max(gap, math.hypot(a.end[0] - b.start[0], a.end[1] - b.start[1]))
        ta, tb = a.tangent_at_end(), b.tangent_at_start()
        # atan2 of cross and dot: accurate for tiny angles, where acos(dot) is not
        kink = max(kink, abs(math.atan2(float(ta[0] * tb[1] - ta[1] * tb[0]), float(ta @ tb))))
    return gap, kink


def chain_points(chain: list[Primitive], chord_tol: float = 1e-4) -> np.ndarray:
    """A polyline through a chain (each primitive's end point is the next one's start)."""
    parts = [p.points(chord_tol)[:-1] for p in chain]
    return np.vstack(parts)


def rotate_chain(chain: list[Primitive], angle: float) -> list[Primitive]:
    return [p.rotated(angle) for p in chain]


def mirror_chain(chain: list[Primitive]) -> list[Primitive]:
    """Mirror about the y axis and reverse the order, so that the chain runs on."""
    return [p.mirrored().reversed() for p in reversed(chain)]
