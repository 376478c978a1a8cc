"""Tooth positions on the deformed neutral curve: exact and approximate principles
(docs/theory.md section 3).

Both principles give, for a motion parameter ``t`` (``phi1`` exact, ``phi`` approximate), the
pose of the tooth frame S1 in the CS frame S2: the tooth origin ``o2 = rho (sin gamma,
cos gamma)`` and the orientation ``psi = gamma + mu``, with their derivatives in ``t``.
The S1 -> S2 transform is

    x2 =  x1 cos psi + y1 sin psi + rho sin gamma
    y2 = -x1 sin psi + y1 cos psi + rho cos gamma
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss

from gearcad.core.deformation import DeformationModel, gauss_legendre, make_model
from gearcad.core.design import Design
from gearcad.core.geometry2d import s1_to_s2, s2_to_s1

_SHORT_NODES, _SHORT_WEIGHTS = leggauss(5)  # for intervals of a scan cell or less
_TABLE = 256    # nodes of the table of F over one period (panels of period/256 or less)


@dataclass(frozen=True)
class Pose:
    """Pose of S1 in S2 and its rate, for an array of motion parameters ``t``."""

    t: np.ndarray
    phi: np.ndarray       # undeformed angular position of the tooth, rad
    phi1: np.ndarray      # polar angle of the tooth origin after deformation (WG frame), rad
    rho: np.ndarray       # neutral radius at the tooth origin, mm
    gamma: np.ndarray     # polar angle of the tooth origin in S2, rad
    mu: np.ndarray        # radius vector -> tooth axis, rad
    psi: np.ndarray       # orientation of S1 in S2, rad
    psi_t: np.ndarray     # d psi / dt
    o2: np.ndarray        # (2, M) tooth origin in S2, mm
    o2_t: np.ndarray      # (2, M) d o2 / dt, mm/rad

    def place(self, r1: np.ndarray) -> np.ndarray:
        """S1 points ``r1`` (N, 2) -> S2, broadcast to (N, M, 2) over the poses."""
        x2, y2 = s1_to_s2(r1[:, 0:1], r1[:, 1:2], self.psi, self.o2[0], self.o2[1])
        return np.stack([x2, y2], axis=-1)

    def to_tooth(self, p2: np.ndarray) -> np.ndarray:
        """S2 points (N, 2) -> S1 for every pose: (N, M, 2)."""
        x1, y1 = s2_to_s1(p2[:, 0:1], p2[:, 1:2], self.psi, self.o2[0], self.o2[1])
        return np.stack([x1, y1], axis=-1)


class Kinematics:
    """Common interface: ``pose(t)`` and the conversion from the undeformed position."""

    principle = ""

    def __init__(self, design: Design, model: DeformationModel | None = None):
        self.design = design
        self.model = model if model is not None else make_model(design)
        self.r_m = design.r_m
        self.z1, self.z2 = design.z1, design.z2
        self.n = design.lobes

    @property
    def lobe(self) -> tuple[float, float]:
        """The motion-parameter interval of one lobe around the major axis."""
        return (-math.pi / self.n, math.pi / self.n)

    def _assemble(self, t, phi, phi1, rho, rho_t, gamma, gamma_t, mu, mu_t) -> Pose:
        sg, cg = np.sin(gamma), np.cos(gamma)
        o2 = np.stack([rho * sg, rho * cg])
        o2_t = np.stack([rho_t * sg + rho * gamma_t * cg, rho_t * cg - rho * gamma_t * sg])
        return Pose(t=t, phi=phi, phi1=phi1, rho=rho, gamma=gamma, mu=mu, psi=gamma + mu,
                    psi_t=gamma_t + mu_t, o2=o2, o2_t=o2_t)


class ExactKinematics(Kinematics):
    """Exact principle, parameter ``t = phi1`` (docs/theory.md section 3).

    ``phi = F(phi1) = (1/r_m) integral_0^phi1 sqrt(rho^2 + rho'^2)``, evaluated by 48-point
    Gauss-Legendre over at most one lobe period plus whole periods (machine precision for the
    smooth periodic integrand); once, at a table of nodes over one period, after which ``F``
    anywhere is the nearest node's value plus a 5-point panel (the same to rounding).
    """

    principle = "exact"

    def __init__(self, design: Design, model: DeformationModel | None = None):
        super().__init__(design, model)
        p = self.model.period
        k = np.arange(8)
        self._F_period = float(np.sum(gauss_legendre(self.dF, k * p / 8, (k + 1) * p / 8)))
        # F at _TABLE + 1 nodes over [-p/2, p/2] (48-point rule from 0 each): F elsewhere is
        # the nearest node's value plus a short 5-point panel, exact to rounding
        self._nodes = np.linspace(-p / 2, p / 2, _TABLE + 1)
        self._F_nodes = gauss_legendre(self.dF, np.zeros_like(self._nodes), self._nodes)

    def dF(self, g):
        """``dF / dphi1``: the rate of the undeformed position along the neutral curve (the
        arc-length integrand over the undeformed neutral radius)."""
        return self.model.arc_integrand(g) / self.r_m

    def F(self, phi1, anchor: tuple[np.ndarray, np.ndarray] | None = None):
        """Undeformed position of the neutral point at ``phi1``. With ``anchor = (g0, F(g0))``
        integrate only from the nearby ``g0`` (a few Gauss nodes suffice on a short interval)."""
        phi1 = np.asarray(phi1, dtype=float)
        if anchor is not None:
            g0, f0 = anchor
            return f0 + gauss_legendre(self.dF, g0, phi1, _SHORT_NODES, _SHORT_WEIGHTS)
        p = self.model.period
        k = np.floor(phi1 / p + 0.5)
        rest = phi1 - k * p
        j = np.clip(np.rint((rest + p / 2) * (_TABLE / p)).astype(np.intp), 0, _TABLE)
        return k * self._F_period + self._F_nodes[j] + gauss_legendre(
            self.dF, self._nodes[j], rest, _SHORT_NODES, _SHORT_WEIGHTS)

    def F_sorted(self, phi1):
        """F on increasing ``phi1``: F at the first point, then composite Gauss-Legendre panel
        integrals between neighbours, summed (each panel exact to rounding)."""
        phi1 = np.asarray(phi1, dtype=float)
        panels = gauss_legendre(self.dF, phi1[:-1], phi1[1:], _SHORT_NODES, _SHORT_WEIGHTS)
        return self.F(phi1[0]) + np.concatenate([[0.0], np.cumsum(panels)])

    def phi1_of_phi(self, phi):
        """Inverse of F by Newton's method (F' >= 1 - w0/r_m > 0, so it converges fast)."""
        phi = np.asarray(phi, dtype=float)
        # start from the inverse of the node table (linear), then Newton
        p = self.model.period
        k = np.floor(phi / self._F_period + 0.5)
        g = k * p + np.interp(phi - k * self._F_period, self._F_nodes, self._nodes)
        for _ in range(30):
            step = (self.F(g) - phi) / self.dF(g)
            g = g - step
            if np.all(np.abs(step) < 1e-15):
                break
        return g

    def pose(self, t, anchor=None, increasing: bool = False) -> Pose:
        """Pose at ``t``; ``anchor = (t0, F(t0))`` with ``t0`` near ``t`` or ``increasing=True``
        for a sorted grid make the undeformed position cheaper to evaluate, not less exact."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        md = self.model
        rho, rho1, rho2 = md.rho_derivatives(t)
        phi = self.F_sorted(t) if increasing and anchor is None and t.size > 1 else self.F(t, anchor)
        big = rho * rho + rho1 * rho1
        gamma = t - self.z1 / self.z2 * phi
        gamma_t = 1.0 - self.z1 / self.z2 * np.sqrt(big) / self.r_m
        mu = np.arctan2(-rho1, rho)
        mu_t = (rho1 * rho1 - rho * rho2) / big
        return self._assemble(t, phi, t, rho, rho1, gamma, gamma_t, mu, mu_t)

    def pose_at_phi(self, phi) -> Pose:
        return self.pose(self.phi1_of_phi(phi))


class ApproximateKinematics(Kinematics):
    """Approximate (small-deformation) principle, parameter ``t = phi`` (docs/theory.md section 3):
    ``w = w(phi)``, ``v = -integral_0^phi w``, ``phi1 = phi + v/r_m``, ``rho = r_m + w``,
    ``mu = -w'/r_m``, ``gamma = (z2 - z1)/z2 phi + v/r_m``."""

    principle = "approximate"

    def pose(self, t, anchor=None, increasing: bool = False) -> Pose:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        md = self.model
        w, w1, w2 = md.w(t), md.w(t, 1), md.w(t, 2)
        v = -md.w_integral(t)
        rm = self.r_m
        phi1 = t + v / rm
        rho = md.r_base + w
        gamma = (self.z2 - self.z1) / self.z2 * t + v / rm
        gamma_t = (self.z2 - self.z1) / self.z2 - w / rm
        mu = -w1 / rm
        mu_t = -w2 / rm
        return self._assemble(t, t, phi1, rho, w1, gamma, gamma_t, mu, mu_t)

    def pose_at_phi(self, phi) -> Pose:
        return self.pose(phi)


def make_kinematics(design: Design, principle: str = "exact",
                    model: DeformationModel | None = None) -> Kinematics:
    if principle == "exact":
        return ExactKinematics(design, model)
    if principle == "approximate":
        return ApproximateKinematics(design, model)
    raise ValueError(f"principle = {principle!r}: must be 'exact' or 'approximate'")
