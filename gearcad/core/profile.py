"""The flexspline double-circular-arc tooth in its frame S1 (docs/theory.md section 2).

The right flank is traced from the tip A down to the root D by arc length ``s``:
convex arc AB (``s`` in [0, l1]), straight BC (``s`` in [l1, l2]), concave arc CD
(``s`` in [l2, l3]). The normal points out of the tooth material, ``n = (cos t, sin t)``.

With a parameter set that is not exactly G1 (published sets are rounded), B and C are the
points of the two arcs at ``delta_L`` and the straight piece joins them, so the outline never
has a gap; its length is ``|BC|`` and its normal is the perpendicular of B->C. The size of the
kink is reported by :func:`gearcad.core.design.g1_residuals`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gearcad.core.geometry2d import Arc, Line, mirror_chain

if TYPE_CHECKING:                      # annotations only: the design imports no profile
    from gearcad.core.design import Design, ToothParams

SEGMENTS = ("convex", "tangent", "concave")


@dataclass(frozen=True)
class ToothProfile:
    """Right flank of the FS tooth; all lengths in mm, angles in rad."""

    tooth: ToothParams
    module: float
    Oa: tuple[float, float]
    Of: tuple[float, float]
    alpha_a: float
    t_D: float
    A: tuple[float, float]
    B: tuple[float, float]
    C: tuple[float, float]
    D: tuple[float, float]
    l1: float
    l2: float
    l3: float
    u_bc: tuple[float, float]

    @classmethod
    def from_params(cls, tooth: ToothParams, module: float) -> "ToothProfile":
        t = tooth
        yp = t.hf + t.ds
        oa = np.array([-t.la, yp - t.Xa])
        of = np.array([math.pi * module / 2 + t.lf, yp + t.Xf])
        alpha_a = math.asin((t.ha + t.Xa) / t.rho_a)
        t_d = math.asin((t.Xf + t.hf) / t.rho_f)
        cl, sl = math.cos(t.delta_L), math.sin(t.delta_L)
        a = oa + t.rho_a * np.array([math.cos(alpha_a), math.sin(alpha_a)])
        b = oa + t.rho_a * np.array([cl, sl])
        c = of - t.rho_f * np.array([cl, sl])
        d = of - t.rho_f * np.array([math.cos(t_d), math.sin(t_d)])
        bc = c - b
        lbc = float(np.hypot(*bc))
        u = bc / lbc if lbc > 0 else np.array([sl, -cl])
        l1 = t.rho_a * (alpha_a - t.delta_L)
        l2 = l1 + lbc
        l3 = l2 + t.rho_f * (t_d - t.delta_L)
        tp = lambda v: (float(v[0]), float(v[1]))  # noqa: E731
        return cls(tooth=t, module=module, Oa=tp(oa), Of=tp(of), alpha_a=alpha_a, t_D=t_d,
                   A=tp(a), B=tp(b), C=tp(c), D=tp(d), l1=l1, l2=l2, l3=l3, u_bc=tp(u))

    @classmethod
    def from_design(cls, design: Design) -> "ToothProfile":
        return cls.from_params(design.tooth, design.module)

    # -----------------------------------------------------------------------------------------
    @property
    def y_tip(self) -> float:
        return self.tooth.h + self.tooth.ds

    @property
    def y_root(self) -> float:
        return self.tooth.ds

    @property
    def y_pitch(self) -> float:
        return self.tooth.hf + self.tooth.ds

    def segment_index(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.where(s <= self.l1, 0, np.where(s <= self.l2, 1, 2))

    def evaluate(self, s):
        """Points, unit tangents (d r/ds), outward normals and signed curvature at ``s``.

        Curvature is +1/rho_a on the convex arc, 0 on BC and -1/rho_f on the concave arc.
        Returns ``(r, tangent, normal, curvature, segment)``; ``r`` etc. have shape (N, 2).
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        th = self.tooth
        seg = self.segment_index(s)
        ang = np.empty_like(s)
        r = np.empty((s.size, 2))
        k = np.empty_like(s)
        m0, m1, m2 = seg == 0, seg == 1, seg == 2
        # convex AB
        ang[m0] = self.alpha_a - s[m0] / th.rho_a
        r[m0, 0] = self.Oa[0] + th.rho_a * np.cos(ang[m0])
        r[m0, 1] = self.Oa[1] + th.rho_a * np.sin(ang[m0])
        k[m0] = 1.0 / th.rho_a
        # straight BC
        ds_ = s[m1] - self.l1
        r[m1, 0] = self.B[0] + ds_ * self.u_bc[0]
        r[m1, 1] = self.B[1] + ds_ * self.u_bc[1]
        ang[m1] = math.atan2(self.u_bc[0], -self.u_bc[1])
        k[m1] = 0.0
        # concave CD
        ang[m2] = th.delta_L + (s[m2] - self.l2) / th.rho_f
        r[m2, 0] = self.Of[0] - th.rho_f * np.cos(ang[m2])
        r[m2, 1] = self.Of[1] - th.rho_f * np.sin(ang[m2])
        k[m2] = -1.0 / th.rho_f
        normal = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        tangent = np.stack([normal[:, 1], -normal[:, 0]], axis=1)
        return r, tangent, normal, k, seg

    def samples(self, n: int) -> np.ndarray:
        """``n`` arc-length samples uniform over [0, l3] (the published sampling)."""
        return np.linspace(0.0, self.l3, int(n))

    def flank_x(self, y) -> np.ndarray:
        """x1 of the right flank at height ``y1`` (the flank is a graph over y in [ds, tip])."""
        th = self.tooth
        y = np.clip(np.asarray(y, dtype=float), self.y_root, self.y_tip)
        xa = self.Oa[0] + np.sqrt(np.maximum(th.rho_a**2 - (y - self.Oa[1]) ** 2, 0.0))
        xf = self.Of[0] - np.sqrt(np.maximum(th.rho_f**2 - (self.Of[1] - y) ** 2, 0.0))
        drop = self.B[1] - self.C[1]
        slope = (self.C[0] - self.B[0]) / drop if drop > 0 else 0.0  # hl = 0: no straight piece
        xl = self.B[0] + (self.B[1] - y) * slope
        return np.where(y >= self.B[1], xa, np.where(y <= self.C[1], xf, xl))

    def depth(self, x, y) -> np.ndarray:
        """Signed depth of S1 points inside the FS material (tooth and rim below the root
        line), positive inside. Measured horizontally to the flank or vertically to the tip and
        root lines; its sign is exact, its size a local distance."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        inside_flank = self.flank_x(y) - np.abs(x)
        return np.minimum(self.y_tip - y, np.maximum(self.y_root - y, inside_flank))

    def signed_distance(self, x, y) -> np.ndarray:
        """Signed Euclidean distance of S1 points from the FS outline (flanks, tip line, root
        line to half a pitch), positive inside the material; the sign is that of
        :meth:`depth`, the size the closed-form distance to the nearest primitive."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast(x, y).shape
        pts = np.column_stack([np.abs(np.broadcast_to(x, shape)).ravel(),
                               np.broadcast_to(y, shape).ravel()])
        half_pitch = math.pi * self.module / 2
        parts = self.flank_chain() + [Line((0.0, self.y_tip), self.A),
                                      Line(self.D, (half_pitch, self.y_root))]
        dist = np.min([p.distance(pts) for p in parts], axis=0).reshape(shape)
        return np.where(self.depth(x, y) > 0, dist, -dist)

    def flank_chain(self) -> list:
        """The right flank as exact primitives, tip A to root D."""
        th = self.tooth
        return [Arc(self.Oa, th.rho_a, self.A, self.B), Line(self.B, self.C),
                Arc(self.Of, th.rho_f, self.C, self.D)]

    def tooth_chain(self) -> list:
        """The whole tooth in S1, root to root: left flank D'->A', tip line A'->A, right flank
        A->D (open at the root; the rim closes it)."""
        right = self.flank_chain()
        left = mirror_chain(right)
        return left + [Line(left[-1].end, right[0].start)] + right
