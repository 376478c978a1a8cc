"""The fast solve of the automatic axial law: the sweep of one coning factor on poses computed
once (SectionSweep), the restricted secant evaluations (PoseBounds) and their acceptance by
full sweeps, against the plain solve in which every evaluation is a full section_clearance."""

from __future__ import annotations

import numpy as np
import pytest

from gearcad.core.errors import DesignError

REF_MOD = {"axial": "auto", "backlash_allowance": 2.0, "tip_relief": 1.0,
           "tip_relief_length": 30.0}


def _shift_tol():
    """How far apart two end shifts that both meet the solve tolerance can lie, mm."""
    from gearcad.checks.axial import CLEARANCE_PER_SHIFT, SOLVE_TOL

    return 2 * SOLVE_TOL / CLEARANCE_PER_SHIFT


@pytest.fixture(scope="module")
def reference(reference_design, exact_analysis):
    """The reference with the automatic law: design, CS, modification, both solves."""
    from gearcad.checks.axial import auto_law
    from gearcad.core.modification import modification_of

    d = reference_design.replace(modification=REF_MOD)
    cs = exact_analysis.cs
    mod = modification_of(d)
    return d, cs, mod, auto_law(d, cs, mod), auto_law(d, cs, mod, fast=False)


def _end_values(law):
    e = law.end_values
    return np.array([e["shift_front"], e["shift_rear"]])


def _front_profile(d, mod, x):
    from gearcad.core.modification import AxialLaw, section_profile

    z = mod.law.zeta_front
    return section_profile(d, mod, z, AxialLaw(shift_front=x / z, zeta_front=z,
                                               zeta_rear=mod.law.zeta_rear))


@pytest.mark.parametrize("where, shift", [("front", 0.0), ("front", -27e-3), ("rear", -20e-3),
                                          ("nominal", 0.0)])
def test_section_sweep_is_the_engine_at_every_pose(reference, where, shift):
    """Every pose of a SectionSweep is the ModifiedEngine's clearance there, and its minimum
    is section_clearance's (tip relief and allowance included)."""
    from gearcad.checks.axial import SectionSweep, section_clearance, section_engine
    from gearcad.core.modification import AxialLaw, coning_factor, section_profile

    d, cs, mod, _, _ = reference
    zeta = {"front": mod.law.zeta_front, "rear": -mod.law.zeta_rear, "nominal": 0.0}[where]
    law = AxialLaw(shift_front=shift / mod.law.zeta_front, shift_rear=shift / mod.law.zeta_rear,
                   zeta_front=mod.law.zeta_front, zeta_rear=mod.law.zeta_rear)
    prof = section_profile(d, mod, zeta, law)
    assert prof.relieved
    f = float(coning_factor(d, zeta))
    sw = SectionSweep(d, cs, f)
    c = sw.right(prof)
    eng = section_engine(d, cs, prof, f)
    np.testing.assert_allclose(c, eng.right_clearance(eng.poses(sw.phi)), rtol=0, atol=1e-12)
    assert c.min() == pytest.approx(section_clearance(d, cs, prof, f)["min_clearance"],
                                    abs=1e-12)
    # the two sides' positions are one set: about half the sweep's positions
    assert sw.size < 0.51 * 2 * 80 * 181
    # a subset gives the same numbers at its poses
    idx = np.flatnonzero(c < np.quantile(c, 0.1))
    np.testing.assert_array_equal(sw.right(prof, idx), c[idx])


def test_fast_law_is_the_plain_law_on_the_reference(reference):
    d, cs, mod, fast, plain = reference
    assert fast["target"] == pytest.approx(plain["target"], abs=1e-12)
    np.testing.assert_allclose(_end_values(fast["law"]), _end_values(plain["law"]), rtol=0,
                               atol=_shift_tol())
    # here every restricted minimum is the full sweep's: the same steps, the same law
    np.testing.assert_allclose(_end_values(fast["law"]), _end_values(plain["law"]), rtol=0,
                               atol=1e-9)
    assert fast["evaluations"] == plain["evaluations"]
    assert fast["full_sweeps"] < plain["full_sweeps"]
    assert fast["steepened_um_per_mm"].keys() == plain["steepened_um_per_mm"].keys()
    for k, v in fast["steepened_um_per_mm"].items():
        assert v == pytest.approx(plain["steepened_um_per_mm"][k], abs=1e-6)


def test_restricted_minimum_is_the_full_sweep_minimum_at_the_solution(reference):
    """From the full sweep of the front end section at zero shift, the poses PoseBounds keeps
    at the solved shift hold the full sweep's minimum there, and they are few."""
    from gearcad.checks.axial import PoseBounds, SectionSweep
    from gearcad.core.modification import coning_factor

    d, cs, mod, fast, _ = reference
    x = fast["law"].end_values["shift_front"]
    sw = SectionSweep(d, cs, float(coning_factor(d, mod.law.zeta_front)))
    bounds = PoseBounds(0.0, sw.right(_front_profile(d, mod, 0.0)))
    keep = bounds.keep(x)
    full = sw.right(_front_profile(d, mod, x))
    got = sw.right(_front_profile(d, mod, x), np.flatnonzero(keep))
    assert got.min() == full.min()
    assert keep.mean() < 0.5
    # the bound holds at every pose: a shift moves a pose's clearance by at most |dx|
    assert np.all(np.abs(full - bounds.v) <= 1.0 * abs(x) + 1e-12)
    # closer to the shift of the last exact values, fewer poses
    bounds.update(x, np.flatnonzero(keep), got)
    near = bounds.keep(x + 1e-4)
    assert near.sum() < keep.sum()
    assert sw.right(_front_profile(d, mod, x + 1e-4), np.flatnonzero(near)).min() == \
        sw.right(_front_profile(d, mod, x + 1e-4)).min()


def test_wrong_restrictions_are_caught_by_the_full_sweep(reference, monkeypatch):
    """With bounds that keep only the poses of the last minimum, the restricted minima are
    wrong; the full sweep at the solution disagrees, the solve goes on with full sweeps and
    ends at the plain solve's root."""
    from gearcad.checks import axial

    d, cs, mod, fast, plain = reference
    monkeypatch.setattr(axial, "RESTRICT_LIPSCHITZ", 0.0)
    monkeypatch.setattr(axial, "RESTRICT_MARGIN", 0.0)
    got = axial.auto_law(d, cs, mod)
    assert got["full_sweeps"] > fast["full_sweeps"]        # the solve went on with full sweeps
    np.testing.assert_allclose(_end_values(got["law"]), _end_values(plain["law"]), rtol=0,
                               atol=_shift_tol())
    # each end section meets the target by a full sweep
    from gearcad.core.modification import coning_factor, section_profile

    for zeta in (mod.law.zeta_front, -mod.law.zeta_rear):
        prof = section_profile(d, mod, zeta, got["law"])
        c = axial.section_clearance(d, cs, prof, float(coning_factor(d, zeta)))
        assert c["min_clearance"] >= got["target"] - axial.SOLVE_TOL


def _random_modified(n, seed):
    from designs import random_designs

    out = []
    for d in random_designs(n, seed=seed):
        try:
            out.append(d.replace(modification={"axial": "auto", "backlash_allowance": 2.0}))
        except DesignError:
            continue
    return out


@pytest.mark.parametrize("design", _random_modified(3, seed=17), ids=lambda d: d.name)
def test_fast_law_is_the_plain_law_on_random_designs(design):
    from gearcad.checks.axial import auto_law
    from gearcad.core.analysis import analyze
    from gearcad.core.modification import modification_of

    a = analyze(design, "exact", "envelope", 401)
    mod = modification_of(design)
    fast = auto_law(design, a.cs, mod, angles=61)
    plain = auto_law(design, a.cs, mod, angles=61, fast=False)
    assert fast["target"] == pytest.approx(plain["target"], abs=1e-12)
    np.testing.assert_allclose(_end_values(fast["law"]), _end_values(plain["law"]), rtol=0,
                               atol=_shift_tol())
    assert fast["steepened_um_per_mm"].keys() == plain["steepened_um_per_mm"].keys()
