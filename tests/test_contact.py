"""Hertz line contact and EHL film: analytic identities and the reference design's curvatures."""

import math

import numpy as np
import pytest

from gearcad.engineering.contact import (ContactInputs, contact_quantities, dowson_higginson,
                             effective_modulus, hertz_line)


def test_hertz_against_hand_values_and_identity():
    E = effective_modulus(206000, 0.3, 206000, 0.3)
    assert E == pytest.approx(206000 / (2 * 0.91))
    a, p0 = hertz_line(100.0, 10.0, E)
    assert a == pytest.approx(math.sqrt(4 * 100 * 10 / (math.pi * E)))
    # the load is the integral of the elliptic pressure: q = pi a p0 / 2
    assert 0.5 * math.pi * a * p0 == pytest.approx(100.0, rel=1e-12)
    assert p0 == pytest.approx(600.24, abs=0.01)  # sqrt(100 * 113187 / (10 pi))


def test_dowson_higginson_exponents():
    base = dowson_higginson(0.02, 1e-7, 1000.0, 5.0, 2.2e5, 20.0)
    assert dowson_higginson(0.02, 1e-7, 2000.0, 5.0, 2.2e5, 20.0) / base == pytest.approx(2**0.7)
    assert dowson_higginson(0.04, 1e-7, 1000.0, 5.0, 2.2e5, 20.0) / base == pytest.approx(2**0.54)
    assert dowson_higginson(0.02, 1e-7, 1000.0, 10.0, 2.2e5, 20.0) / base == pytest.approx(2**0.43)
    assert dowson_higginson(0.02, 1e-7, 1000.0, 5.0, 2.2e5, 40.0) / base == pytest.approx(2**-0.13)
    # dimensionally consistent: the same film in metres from SI inputs
    si = dowson_higginson(20e-9, 0.1, 1.0, 5e-3, 2.2e11, 2e4)
    assert si == pytest.approx(base * 1e-3, rel=1e-9)


def test_reference_curvatures(exact_analysis):
    cq = contact_quantities(exact_analysis)
    cs = exact_analysis.cs
    # region 2: FS convex arc against the CS convex flank, convex-convex
    m = cq.branch == 2
    expect = 1 / (1 / 0.6 + 1 / cs.convex.radius)
    assert np.median(cq.R[m]) == pytest.approx(expect, rel=0.05)
    # region 1 of the convex arc: near-conforming convex-concave, R >> both radii
    m1 = (cq.branch == 1) & (cq.segment == 0)
    assert np.median(cq.R[m1]) > 10.0 and np.all(cq.R[m1] > 0.6)
    assert np.all(cq.p0[m1] < cq.p0[m].min())
    assert all(np.isfinite(v) for row in cq.summary() for v in row.values())


def test_inputs_default_and_template(reference_design):
    inp = ContactInputs.from_design(reference_design)
    assert inp.alpha == pytest.approx(0.02) and inp.eta0 == pytest.approx(1e-7)
    assert inp.omega == pytest.approx(2000 * 2 * math.pi / 60)
