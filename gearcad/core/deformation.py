"""Wave-generator deformation models of the FS neutral curve (docs/theory.md section 3).

A model gives the neutral radius ``rho(g) = r_b + w(g)`` and its first two derivatives with
respect to the polar angle ``g`` (measured from the major axis, clockwise). ``r_b`` is the base
radius: ``r_m`` unless the neutral length is preserved. New models (a cam with a flexible
bearing, four rollers) only have to implement :meth:`w`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss

from gearcad.core.design import Design

_GL_NODES, _GL_WEIGHTS = leggauss(48)


def gauss_legendre(fun, a, b, nodes=_GL_NODES, weights=_GL_WEIGHTS):
    """Vectorised Gauss-Legendre integral of ``fun`` from ``a`` to ``b`` (arrays)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    half = 0.5 * (b - a)
    mid = 0.5 * (b + a)
    x = mid[..., None] + half[..., None] * nodes
    return half * np.sum(fun(x) * weights, axis=-1)


@dataclass(frozen=True)
class DeformationModel:
    """Base: ``w(g, d)`` is the d-th derivative (d = 0, 1, 2) of the radial deformation."""

    r_m: float
    w0: float
    lobes: int
    r_base: float

    @property
    def period(self) -> float:
        return 2.0 * math.pi / self.lobes

    def w(self, g, d: int = 0):  # pragma: no cover - interface
        raise NotImplementedError

    def rho(self, g, d: int = 0):
        return (self.r_base if d == 0 else 0.0) + self.w(g, d)

    def rho_derivatives(self, g):
        """``(rho, rho', rho'')`` at ``g`` (models may share work between them)."""
        return self.rho(g), self.rho(g, 1), self.rho(g, 2)

    def arc_integrand(self, g):
        """``sqrt(rho^2 + rho'^2)``: the neutral curve's length per radian of polar angle."""
        r = self.rho(g)
        rp = self.rho(g, 1)
        return np.sqrt(r * r + rp * rp)

    def w_integral(self, g):
        """``integral_0^g w dg`` (used by the approximate principle with ``w`` of ``phi``)."""
        return gauss_legendre(lambda x: self.w(x), np.zeros_like(np.asarray(g, float)), g)

    def neutral_length(self) -> float:
        """Length of the deformed neutral curve over a full turn, mm."""
        p = self.period
        k = np.arange(8)
        return float(self.lobes * np.sum(gauss_legendre(self.arc_integrand, k * p / 8,
                                                        (k + 1) * p / 8)))


@dataclass(frozen=True)
class CosineModel(DeformationModel):
    """``w = w0 cos(n g)``: the usual model of an elliptical WG, any number of lobes."""

    def w(self, g, d: int = 0):
        n = self.lobes
        g = np.asarray(g, dtype=float)
        if d == 0:
            return self.w0 * np.cos(n * g)
        if d == 1:
            return -n * self.w0 * np.sin(n * g)
        if d == 2:
            return -n * n * self.w0 * np.cos(n * g)
        raise ValueError(f"derivative order d = {d}: must be 0, 1 or 2")

    def w_integral(self, g):
        return self.w0 / self.lobes * np.sin(self.lobes * np.asarray(g, dtype=float))

    def rho_derivatives(self, g):
        n = self.lobes
        ng = n * np.asarray(g, dtype=float)
        c = self.w0 * np.cos(ng)
        return self.r_base + c, -n * self.w0 * np.sin(ng), -n * n * c

    def arc_integrand(self, g):
        ng = self.lobes * np.asarray(g, dtype=float)
        r = self.r_base + self.w0 * np.cos(ng)
        rp = self.lobes * self.w0 * np.sin(ng)
        return np.sqrt(r * r + rp * rp)


@dataclass(frozen=True)
class EllipseModel(DeformationModel):
    """Neutral curve an ellipse with semi-axes ``r_b + w0`` (major, along y_H) and ``r_b - w0``.

    In polar form ``rho = (sin^2 g / b^2 + cos^2 g / a^2)^(-1/2)``.
    """

    def _u(self, g, d):
        a = self.r_base + self.w0
        b = self.r_base - self.w0
        k = 1.0 / b**2 - 1.0 / a**2
        g = np.asarray(g, dtype=float)
        if d == 0:
            return 1.0 / a**2 + k * np.sin(g) ** 2
        if d == 1:
            return k * np.sin(2 * g)
        return 2 * k * np.cos(2 * g)

    def rho(self, g, d: int = 0):
        u = self._u(g, 0)
        if d == 0:
            return u**-0.5
        up = self._u(g, 1)
        if d == 1:
            return -0.5 * u**-1.5 * up
        if d == 2:
            return 0.75 * u**-2.5 * up**2 - 0.5 * u**-1.5 * self._u(g, 2)
        raise ValueError(f"derivative order d = {d}: must be 0, 1 or 2")

    def w(self, g, d: int = 0):
        return self.rho(g, d) - (self.r_base if d == 0 else 0.0)


MODELS = {"cosine": CosineModel, "ellipse": EllipseModel}


def make_model(design: Design) -> DeformationModel:
    """The design's deformation model; with ``preserve_neutral_length`` the base radius is
    solved so that the deformed neutral curve is exactly ``2 pi r_m`` long."""
    cls = MODELS[design.model]
    r_m = design.r_m
    base = cls(r_m=r_m, w0=design.w0, lobes=design.lobes, r_base=r_m)
    if not design.preserve_neutral_length:
        return base
    target = 2 * math.pi * r_m

    def excess(rb):
        return cls(r_m=r_m, w0=design.w0, lobes=design.lobes, r_base=rb).neutral_length() - target

    from scipy.optimize import brentq   # imported here: scipy.optimize takes 0.3 s to load

    rb = brentq(excess, r_m - 2 * design.w0, r_m + design.w0, xtol=1e-15, rtol=1e-15)
    return cls(r_m=r_m, w0=design.w0, lobes=design.lobes, r_base=rb)


def neutral_length_mismatch(model: DeformationModel) -> float:
    """Deformed minus undeformed neutral length, mm (0 when the length is preserved)."""
    return model.neutral_length() - 2 * math.pi * model.r_m
