"""The 2D sweep computed once per class of teeth that stand at the same place of the lobe
pattern gives the numbers of the tooth-by-tooth sweep, and the coning sections that reuse the
main sweep for the nominal section give the numbers of their own sweeps."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gearcad.checks.clearance import sweep, tooth_period
from gearcad.checks.coning import coning_check, coning_factors


def test_tooth_period(reference_design):
    assert tooth_period(reference_design) == reference_design.z1 // 2
    assert tooth_period(replace(reference_design, lobes=3)) == reference_design.z1
    assert tooth_period(replace(reference_design, z1=159, lobes=3)) == 53


def test_sweep_by_period_equals_every_tooth(engine):
    fast = sweep(engine, 61)
    full = sweep(engine, 61, by_period=False)
    assert np.array_equal(fast.phi, full.phi)
    assert np.abs(fast.right - full.right).max() < 1e-12
    assert np.abs(fast.left - full.left).max() < 1e-12
    # twins (teeth half a gear apart on two lobes) stand at the same place
    p = tooth_period(engine.design)
    assert np.abs(full.right[:p] - full.right[p:2 * p]).max() < 1e-12
    assert np.unravel_index(np.argmin(fast.both), fast.both.shape) == \
        np.unravel_index(np.argmin(full.both), full.both.shape)


def test_coning_reuses_the_nominal_sweep(reference_design, exact_analysis, engine):
    a = exact_analysis
    f = coning_factors(reference_design)
    assert f[1] == 1.0
    own = coning_check(reference_design, a.profile, a.cs, f, 61, 4)
    reused = coning_check(reference_design, a.profile, a.cs, f, 61, 4,
                          nominal=(engine, sweep(engine, 61)))
    for x, y in zip(own, reused):
        assert x.keys() == y.keys()
        for k, v in x.items():
            if isinstance(v, float):
                assert y[k] == pytest.approx(v, abs=1e-12), k
            elif isinstance(v, list):
                assert np.allclose(np.array(y[k], float), np.array(v, float), atol=1e-12,
                                   rtol=0, equal_nan=True), k
            else:
                assert y[k] == v, k
