"""Least-squares circle fit: recovery, geometric (not algebraic) optimum, conditioning."""

import numpy as np
import pytest

from gearcad.core.errors import SolveError
from gearcad.core.fitting import fit_circle, kasa_fit


def arc(c, r, a0, a1, n=200):
    a = np.linspace(a0, a1, n)
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])


def test_exact_points_are_recovered():
    pts = arc((0.68, 25.79), 0.5, 2.5, 2.9)
    f = fit_circle(pts)
    assert f.center == pytest.approx((0.68, 25.79), abs=1e-10)
    assert f.radius == pytest.approx(0.5, abs=1e-10)
    assert f.rms < 1e-12 and f.max_deviation < 1e-12
    assert f.arc_span == pytest.approx(0.4, abs=1e-12)


def test_geometric_fit_beats_algebraic_on_noisy_short_arc():
    rng = np.random.default_rng(3)
    pts = arc((-0.43, 25.6), 0.62, 0.3, 0.6)
    normal = (pts - [-0.43, 25.6]) / 0.62
    noisy = pts + normal * rng.normal(0, 2e-4, (len(pts), 1))
    f = fit_circle(noisy)
    c, r = kasa_fit(noisy)
    geo = np.hypot(*(noisy - np.asarray(f.center)).T) - f.radius
    alg = np.hypot(*(noisy - c).T) - r
    assert np.sum(geo**2) <= np.sum(alg**2) + 1e-18
    # the short arc is ill-conditioned: centre and radius move together far more than the
    # curve does; the reported sigma says so
    assert f.sigma_radius > 5 * 2e-4 / np.sqrt(len(pts))
    assert f.cond > 50


def test_conditioning_grows_as_the_arc_shortens():
    conds = [fit_circle(arc((0, 0), 1.0, 0, span)).cond for span in (2.0, 0.5, 0.1)]
    assert conds[0] < conds[1] < conds[2]
    assert fit_circle(arc((0, 0), 1.0, 0, 0.02)).ill_conditioned


def test_degenerate_input():
    with pytest.raises(SolveError, match="at least 3 points"):
        fit_circle(np.zeros((2, 2)))
