"""Deformation and kinematics: quadrature accuracy, closed forms, exact vs approximate."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import ellipeinc

from gearcad.core.deformation import make_model, neutral_length_mismatch
from gearcad.core.kinematics import ApproximateKinematics, ExactKinematics


def test_F_matches_adaptive_quadrature(reference_design):
    kin = ExactKinematics(reference_design)
    md = kin.model
    g = np.array([-2.9, -0.7, 0.0, 0.05, 0.4, 1.2, 1.5707963, 3.3, 7.1])
    ref = [quad(lambda x: float(md.arc_integrand(x)) / md.r_m, 0, gi, epsabs=1e-16, epsrel=1e-13,
                limit=200)[0] for gi in g]
    assert np.allclose(kin.F(g), ref, rtol=0, atol=5e-15)
    # F on a sorted grid (cumulative panels) equals F evaluated point by point
    grid = np.linspace(-1.5, 1.5, 1025)
    assert np.max(np.abs(kin.F_sorted(grid) - kin.F(grid))) < 5e-15
    # the inverse
    phi = np.linspace(-3, 3, 101)
    assert np.max(np.abs(kin.F(kin.phi1_of_phi(phi)) - phi)) < 1e-15


def test_ellipse_arc_length_closed_form(reference_design):
    """Polar angle g on the ellipse x = b sin u, y = a cos u has tan g = (b/a) tan u, and the
    arc length from the major axis is a E(u | 1 - b^2/a^2) (complete with the incomplete
    elliptic integral of the second kind)."""
    d = replace(reference_design, model="ellipse")
    kin = ExactKinematics(d)
    a = d.r_m + d.w0
    b = d.r_m - d.w0
    g = np.array([0.1, 0.5, 1.0, 1.4])
    u = np.arctan(a / b * np.tan(g))
    # arc length of x = b sin u, y = a cos u: integral sqrt(b^2 cos^2 + a^2 sin^2) du
    m = 1 - (a * a) / (b * b)
    length = b * ellipeinc(u, m)
    assert np.allclose(kin.F(g) * d.r_m, length, rtol=1e-13)
    # the polar radius really lies on the ellipse
    rho = kin.model.rho(g)
    assert np.allclose((rho * np.sin(g) / b) ** 2 + (rho * np.cos(g) / a) ** 2, 1.0, atol=1e-15)


def test_model_derivatives_by_finite_differences(reference_design):
    for model in ("cosine", "ellipse"):
        md = make_model(replace(reference_design, model=model))
        g = np.linspace(-1.5, 1.5, 41)
        h = 1e-5
        d1 = (md.rho(g + h) - md.rho(g - h)) / (2 * h)
        d2 = (md.rho(g + h) - 2 * md.rho(g) + md.rho(g - h)) / h**2
        assert np.allclose(md.rho(g, 1), d1, atol=1e-8), model
        assert np.allclose(md.rho(g, 2), d2, atol=2e-4), model


def test_preserved_neutral_length(reference_design):
    md = make_model(reference_design)
    assert neutral_length_mismatch(md) == pytest.approx(0.02565, abs=5e-5)  # ~165 ppm
    md2 = make_model(replace(reference_design, preserve_neutral_length=True))
    assert abs(neutral_length_mismatch(md2)) < 1e-10
    assert md2.r_base < md.r_base
    kin = ExactKinematics(replace(reference_design, preserve_neutral_length=True))
    # an inextensible neutral curve: one full turn of phi1 is one full turn of phi
    assert kin.F(2 * math.pi) == pytest.approx(2 * math.pi, abs=1e-12)


def _kinematic_difference(design, w0):
    d = replace(design, w0=w0)
    ex, ap = ExactKinematics(d), ApproximateKinematics(d)
    phi = np.linspace(-math.pi / 2, math.pi / 2, 721)
    pe, pa = ex.pose_at_phi(phi), ap.pose(phi)
    return (np.max(np.abs(pe.phi1 - pa.phi1)), np.max(np.abs(pe.mu - pa.mu)),
            np.max(np.abs(pe.gamma - pa.gamma)), np.max(np.abs(pe.rho - pa.rho)))


def test_exact_and_approximate_differ_at_second_order(reference_design):
    r_m = reference_design.r_m
    w0 = reference_design.w0
    big = np.array(_kinematic_difference(reference_design, w0))
    small = np.array(_kinematic_difference(reference_design, w0 / 4))
    eps2 = (w0 / r_m) ** 2
    # phi1, mu, gamma differ by O((w0/r_m)^2) (rho by O(w0^2/r_m) mm) ...
    assert np.all(big[:3] < 4 * eps2) and big[3] < 4 * eps2 * r_m
    assert np.all(big[:3] > 0.05 * eps2)
    # ... and converge quadratically: w0/4 reduces the difference 16-fold
    assert np.allclose(big / small, 16.0, rtol=0.05)


def test_pose_rates_match_finite_differences(reference_design):
    for kin in (ExactKinematics(reference_design), ApproximateKinematics(reference_design)):
        t = np.linspace(-1.4, 1.4, 29)
        h = 1e-6
        p, pp, pm = kin.pose(t), kin.pose(t + h), kin.pose(t - h)
        assert np.allclose(p.psi_t, (pp.psi - pm.psi) / (2 * h), atol=1e-8)
        assert np.allclose(p.o2_t, (pp.o2 - pm.o2) / (2 * h), atol=1e-6)
        # psi = gamma + mu, tooth origin at radius rho and polar angle gamma
        assert np.allclose(np.hypot(*p.o2), p.rho, rtol=1e-15)
        assert np.allclose(np.arctan2(p.o2[0], p.o2[1]), p.gamma, atol=1e-15)


def test_many_lobes_cosine(reference_design):
    d = replace(reference_design, lobes=3, z2=163)
    kin = ExactKinematics(d)
    assert kin.lobe == pytest.approx((-math.pi / 3, math.pi / 3))
    # F over one lobe period is the same at every lobe
    assert kin.F(2 * math.pi / 3) * 3 == pytest.approx(kin.F(2 * math.pi), rel=1e-15)
