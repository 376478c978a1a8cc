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


def _rot(p, angle: float) -> Point:
    c, s = math.cos(angle), math.sin(angle)
    return (p[0] * c + p[1] * s, -p[0] * s + p[1] * c)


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

    def mirrored(self) -> "Line":
        return Line(_mirror(self.start), _mirror(self.end))

    def points(self, chord_tol: float = 1e-4, min_points: int = 2) -> np.ndarray:
        n = max(min_points, 2)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return (1 - t) * np.asarray(self.start) + t * np.asarray(self.end)

    def distance(self, pts) -> np.ndarray:
        """Unsigned distance of points (N, 2) from the segment."""
        pts = np.asarray(pts, dtype=float)
        a = np.asarray(self.start)
        d = np.subtract(self.end, self.start)
        L2 = float(d @ d)
        u = np.clip(((pts - a) @ d) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(pts))
        q = a + u[:, None] * d
        return np.hypot(pts[:, 0] - q[:, 0], pts[:, 1] - q[:, 1])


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
        a0, da = self._angles()
        rel = pts - np.asarray(self.center)
        ang = np.arctan2(rel[:, 1], rel[:, 0])
        u = ((ang - a0) * np.sign(da) + 4 * math.pi) % (2 * math.pi)
        on = u <= abs(da)
        radial = np.abs(np.hypot(rel[:, 0], rel[:, 1]) - self.radius)
        ends = np.minimum(np.hypot(*(pts - np.asarray(self.start)).T),
                          np.hypot(*(pts - np.asarray(self.end)).T))
        return np.where(on, radial, ends)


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
