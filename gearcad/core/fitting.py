"""Least-squares circle fit by geometric distance (docs/theory.md section 5).

An algebraic (Kasa) fit starts a Gauss-Newton refinement of the geometric residuals
``|p - c| - R`` (``scipy.optimize.least_squares``). The fit reports RMS and maximum deviation
and how well the data determine the circle: the condition number of the Jacobian and the
standard deviations of centre and radius from the covariance. A short arc leaves the centre
free to slide along the arc's mid-normal while the radius changes with it: large ``cond`` and
a correlation of the radius with the centre near +-1 say so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gearcad.core.errors import SolveError


@dataclass(frozen=True)
class CircleFit:
    center: tuple[float, float]
    radius: float
    rms: float
    max_deviation: float
    cond: float                 # condition number of the Jacobian at the solution
    sigma_center: tuple[float, float]
    sigma_radius: float
    n_points: int
    arc_span: float             # angle subtended by the points at the centre, rad

    @property
    def ill_conditioned(self) -> bool:
        return self.cond > 1e4

    def distance(self, pts) -> np.ndarray:
        """Signed geometric distance of points from the circle (positive outside)."""
        pts = np.asarray(pts, dtype=float)
        return np.hypot(pts[:, 0] - self.center[0], pts[:, 1] - self.center[1]) - self.radius

    def as_dict(self) -> dict:
        return {"center": list(self.center), "radius": self.radius, "rms": self.rms,
                "max_deviation": self.max_deviation, "cond": self.cond,
                "sigma_center": list(self.sigma_center), "sigma_radius": self.sigma_radius,
                "n_points": self.n_points, "arc_span": self.arc_span,
                "ill_conditioned": self.ill_conditioned}


def kasa_fit(pts: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic circle fit: solve x^2 + y^2 + D x + E y + F = 0 in the least-squares sense
    (centred coordinates for numerical stability)."""
    mean = pts.mean(axis=0)
    q = pts - mean
    a = np.column_stack([q[:, 0], q[:, 1], np.ones(len(q))])
    b = -(q[:, 0] ** 2 + q[:, 1] ** 2)
    (dd, ee, ff), *_ = np.linalg.lstsq(a, b, rcond=None)
    c = np.array([-dd / 2, -ee / 2])
    r = np.sqrt(max(c @ c - ff, 0.0))
    return c + mean, float(r)


def fit_circle(points, name: str = "flank") -> CircleFit:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 3:
        raise SolveError(f"{name}: a circle fit needs at least 3 points, got {len(pts)}")
    mean = pts.mean(axis=0)
    q = pts - mean
    c0, r0 = kasa_fit(q)
    if not np.isfinite(r0) or r0 == 0:
        raise SolveError(f"{name}: the points are collinear; no circle fits them")

    def resid(p):
        return np.hypot(q[:, 0] - p[0], q[:, 1] - p[1]) - p[2]

    def jac(p):
        dx, dy = q[:, 0] - p[0], q[:, 1] - p[1]
        dist = np.hypot(dx, dy)
        return np.column_stack([-dx / dist, -dy / dist, -np.ones(len(q))])

    from scipy.optimize import least_squares   # imported here: it takes 0.3 s to load

    sol = least_squares(resid, np.r_[c0, r0], jac=jac, method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=200)
    p = sol.x
    res = resid(p)
    j = jac(p)
    sv = np.linalg.svd(j, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    dof = max(len(q) - 3, 1)
    s2 = float(res @ res) / dof
    try:
        cov = np.linalg.inv(j.T @ j) * s2
        sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sig = np.full(3, np.inf)
    center = p[:2] + mean
    ang = np.unwrap(np.arctan2(pts[:, 1] - center[1], pts[:, 0] - center[0]))
    return CircleFit(center=(float(center[0]), float(center[1])), radius=float(p[2]),
                     rms=float(np.sqrt(np.mean(res**2))), max_deviation=float(np.max(np.abs(res))),
                     cond=cond, sigma_center=(float(sig[0]), float(sig[1])),
                     sigma_radius=float(sig[2]), n_points=int(len(pts)),
                     arc_span=float(ang.max() - ang.min()))
