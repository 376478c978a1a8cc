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


def _same_place(got, want):
    return (got["worst_phi"], got["worst_flank"]) == (want["worst_phi"], want["worst_flank"]) \
        or (got["worst_flank"] != want["worst_flank"]
            and abs(got["worst_phi"] + want["worst_phi"]) <= 1e-12)


@pytest.mark.parametrize("design", [None] + _random_modified(3, seed=23),
                         ids=lambda d: "reference" if d is None else d.name)
def test_a_section_read_on_its_sweep_is_section_clearance(design, reference):
    """What a SectionSweep says of a tooth (minimum, where, flank, interfering pairs) is what
    the full sweep of its section says, at sections across the face width and shifts that
    open and close it, on the reference and seeded designs."""
    from gearcad.checks.axial import SectionSweep, section_clearance
    from gearcad.core.analysis import analyze
    from gearcad.core.modification import AxialLaw, coning_factor, modification_of, \
        section_profile

    if design is None:
        d, cs, mod = reference[:3]
    else:
        d = design
        cs = analyze(d, "exact", "envelope", 401).cs
        mod = modification_of(d)
    rng = np.random.default_rng(7)
    for zeta in (mod.law.zeta_front, 0.4 * mod.law.zeta_front, 0.0, -mod.law.zeta_rear):
        f = float(coning_factor(d, zeta))
        sw = SectionSweep(d, cs, f, 61)
        for x in (0.0, float(rng.uniform(-30e-3, 5e-3))):
            law = AxialLaw(shift_front=x / mod.law.zeta_front, shift_rear=x / mod.law.zeta_rear,
                           zeta_front=mod.law.zeta_front, zeta_rear=mod.law.zeta_rear)
            prof = section_profile(d, mod, zeta, law)
            got, want = sw.section(prof), section_clearance(d, cs, prof, f, 61)
            assert got["min_clearance"] == pytest.approx(want["min_clearance"], abs=1e-12)
            assert _same_place(got, want), (got, want)
            assert got["interfering_pairs"] == want["interfering_pairs"]


def test_the_table_checks_the_law_on_the_poses_it_was_solved_on(reference, monkeypatch):
    """The table of 9 sections meets, to the bit, the sections the automatic law was solved
    and checked at (its end faces, the nominal section, INNER_LEVELS of each half): after the
    solve it makes no section sweep of its own, and its numbers are the plain path's."""
    from gearcad.checks import axial
    from gearcad.checks import clearance as C

    d, cs, mod = reference[:3]
    C.clear_shared()
    solved, _ = axial.resolved(d, cs, mod)
    made = []
    real = axial.SectionSweep.__init__

    def counted(self, *args, **kw):
        made.append(args[2])
        real(self, *args, **kw)

    monkeypatch.setattr(axial.SectionSweep, "__init__", counted)
    table = axial.axial_table(d, cs, solved)
    assert len(table) == 9 and made == []
    assert [r["z_mm"] for r in table] == pytest.approx(np.linspace(0, mod.face_width, 9),
                                                       abs=1e-12)
    with C.plain_path():
        plain = axial.axial_table(d, cs, solved)
    for got, want in zip(table, plain):
        assert got["min_clearance_um"] == pytest.approx(want["min_clearance_um"], abs=1e-9)
        assert _same_place(got, want)
    C.clear_shared()
