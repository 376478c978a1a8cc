"""The 2D check stages with shared pose-only work give the plain path's numbers to the bit.

The shared path (the default, :func:`gearcad.checks.clearance.sharing`) solves each distinct
position's pose once, makes the rim of a tooth's poses once for the whole backlash search and
takes a sweep already made of the same tooth, kinematics, CS and angles again; the plain path
(:func:`gearcad.checks.clearance.plain_path`) computes every stage's poses as they come.
Compared here over the reference, the published set, a three-lobe variant and seeded random
designs: clearances, worst positions (tooth, angle, flank), backlash, coning sections, the
gap map of the loaded behaviour and the whole report of a check. The axial table of a
modified flexspline is the exception: on the shared path its sections read the poses the
automatic law was solved on (:class:`gearcad.checks.axial.SectionSweep`, the two flanks'
positions one pose where they agree to 1e-12 rad), so it agrees with the plain path to
rounding, and a worst place may be named as its mirror image (the same pose).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gearcad.checks import clearance as C
from gearcad.checks.axial import (axial_table, nominal_section_engine, resolved,
                                  section_engine)
from gearcad.core.analysis import analyze
from gearcad.files.templates import load_design

from designs import random_designs

ROOT = Path(__file__).resolve().parents[1]


def _designs():
    ref = load_design(ROOT / "templates" / "hd20-i80-reference.toml")
    pub = load_design(ROOT / "templates" / "hd20-i80-published.toml")
    return {"reference": ref, "published": pub,
            "three-lobe": dataclasses.replace(pub, lobes=3, z2=163),
            **{d.name: d for d in random_designs(2, seed=11)}}


DESIGNS = _designs()


@pytest.fixture(scope="module")
def analyses():
    return {k: analyze(d) for k, d in DESIGNS.items()}


def _both_ways(fun):
    C.clear_shared()
    shared = fun()
    with C.plain_path():
        plain = fun()
    C.clear_shared()
    return shared, plain


def _same_table(shared, plain):
    """The axial tables of the two paths: the same sections, the same minimum clearance to
    rounding, at the same place or its mirror image (left flank at -phi for right at phi)."""
    assert len(shared) == len(plain)
    for s, p in zip(shared, plain):
        assert s.keys() == p.keys()
        for k in s:
            if k == "min_clearance_um":
                assert s[k] == pytest.approx(p[k], abs=1e-9), (s, p)
            elif k not in ("worst_phi", "worst_flank"):
                assert s[k] == p[k], (k, s, p)
        same = (s["worst_phi"], s["worst_flank"]) == (p["worst_phi"], p["worst_flank"])
        mirror = s["worst_flank"] != p["worst_flank"] and \
            abs(s["worst_phi"] + p["worst_phi"]) <= 1e-12
        assert same or mirror, (s, p)


def _worst(sw):
    both = sw.both
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    return (int(sw.teeth[k[0]]), float(sw.theta[k[1]]),
            "right" if sw.right[k] <= sw.left[k] else "left")


@pytest.mark.parametrize("name", list(DESIGNS))
def test_sweep_and_backlash_bit_identical(analyses, name):
    a = analyses[name]
    d = a.design
    eng = nominal_section_engine(d, a.profile, a.cs)
    s, p = _both_ways(lambda: C.sweep(eng, 181))
    for f in ("theta", "teeth", "phi", "right", "left"):
        assert np.array_equal(getattr(s, f), getattr(p, f)), f
    assert _worst(s) == _worst(p)
    # a sweep taken again is the same, and a copy (changing it leaves the kept one alone)
    C.clear_shared()
    first = C.sweep(eng, 181)
    first.right[...] = 0.0
    again = C.sweep(eng, 181)
    assert np.array_equal(again.right, p.right)
    C.clear_shared()
    half = d.z1 // (2 * d.lobes)
    teeth = np.arange(-half, half + 1)
    bs, bp = _both_ways(lambda: eng.backlash(2 * math.pi * teeth / d.z1))
    assert bs.keys() == bp.keys()
    for k in bs:
        assert np.array_equal(bs[k], bp[k], equal_nan=True), k


@pytest.mark.parametrize("name", ["reference", "three-lobe"])
def test_clearance_of_any_positions(analyses, name):
    """Positions with repeats, mirror images and zeros of both signs."""
    a = analyses[name]
    eng = C.ClearanceEngine(a.profile, a.cs, a.kinematics)
    rng = np.random.default_rng(3)
    lo, hi = eng.kin.lobe
    phi = rng.uniform(lo, hi, 700)
    phi = np.concatenate([phi, -phi[:50], phi[:50], [0.0, -0.0, lo, hi]])
    (rs, ls), (rp, lp) = _both_ways(lambda: eng.clearance(phi.reshape(2, -1)))
    assert np.array_equal(rs, rp) and np.array_equal(ls, lp)


def test_coning_axial_and_gaps_bit_identical(analyses):
    from gearcad.checks.coning import coning_check, coning_factors
    from gearcad.checks.mesh_gaps import gap_map
    from gearcad.checks.trajectory import trajectories
    from gearcad.core.modification import modification_of, section_profile

    a = analyses["reference"]
    d = a.design
    mod, _ = resolved(d, a.cs, modification_of(d))
    factors = coning_factors(d)
    b = mod.face_width

    def coning():
        eng = nominal_section_engine(d, a.profile, a.cs)
        engines = [None if z == mod.nominal_z and f == 1.0 else
                   section_engine(d, a.cs, section_profile(d, mod, float(mod.zeta(z))), f)
                   for z, f in zip((0.0, mod.nominal_z, b), factors)]
        return coning_check(d, a.profile, a.cs, factors, 181, 10,
                            nominal=(eng, C.sweep(eng, 181)), engines=engines)

    def table():
        return axial_table(d, a.cs, mod, angles=181)

    def gaps():
        g = gap_map(dataclasses.replace(a, modification=mod), 24)
        return g.sweep.right, g.sweep.left, g.gap_right, g.gap_left

    s, p = _both_ways(coning)
    assert json.dumps(s, sort_keys=True) == json.dumps(p, sort_keys=True)
    _same_table(*_both_ways(table))
    s, p = _both_ways(gaps)
    for x, y in zip(s, p):
        assert np.array_equal(x, y)
    s, p = _both_ways(lambda: trajectories(a.kinematics, a.profile))
    for k in s:
        assert np.array_equal(s[k], p[k]), k


def test_check_report_bit_identical():
    """The whole report of the 2D check of the reference (the automatic law, sweep, backlash,
    trajectories, coning sections, loaded behaviour and axial table)."""
    from gearcad.checks import axial, pipeline
    from gearcad.checks.settings import resolve_settings

    d = DESIGNS["reference"]
    a = analyze(d)
    s = dataclasses.replace(resolve_settings(d, "exact", False, 1001, None), loaded=True)

    def report():
        axial._RESOLVED.clear()
        axial._HOW.clear()
        ctx = pipeline.prepare(d, s, a, progress=None)
        pipeline.run_stages(ctx)
        rep = json.loads(json.dumps(pipeline.report_dict(ctx), default=str))
        table = rep["modification"].pop("sections")
        margin = rep["modification"].pop("margin_um")
        return json.dumps(rep, sort_keys=True), table, margin

    (shared, s_table, s_margin), (plain, p_table, p_margin) = _both_ways(report)
    assert shared == plain
    _same_table(s_table, p_table)
    assert s_margin == pytest.approx(p_margin, abs=1e-9)
