"""The mesh check of the built parts (gearcad.checks.parts_check) on the solids themselves:
it equals the exact 2D engine on the nominal section within its band, it sees a CS turned by
8e-5 rad and the exact-spline flanks, it finds the coning interference of the reference at the
front section, and it refuses a valid STEP file of the wrong part in one line."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("build123d")

from designs import corner_designs  # noqa: E402

from gearcad.checks.clearance import ClearanceEngine  # noqa: E402
from gearcad.checks.parts_check import check_parts  # noqa: E402
from gearcad.checks.parts_input import read_part  # noqa: E402
from gearcad.core.errors import DesignError  # noqa: E402
from gearcad.core.kinematics import make_kinematics  # noqa: E402

ANGLES = 7


def _build(analysis, exact_spline=False, rim_only=False):
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims

    dims = part_dims(analysis.design, analysis)
    csd = dataclasses.replace(dims.circular_spline, exact_spline=exact_spline)
    fs = (P.FlexsplineRim(analysis, dims.flexspline, check=False) if rim_only
          else P.Flexspline(analysis, dims.flexspline))
    return fs, P.CircularSpline(analysis, csd)


@pytest.fixture(scope="module")
def ref_parts(exact_analysis):
    return _build(exact_analysis)


@pytest.fixture(scope="module")
def nominal(exact_analysis, ref_parts):
    return check_parts(exact_analysis, *ref_parts, levels=1, angles=ANGLES, coning=False)


def _engine(a):
    return ClearanceEngine(a.profile, a.cs, make_kinematics(a.design, "exact"))


#: mm: a flank is near contact where the 2D engine's clearance is below this
NEAR = 0.02


def _agree(a, r):
    eng = _engine(a)
    cr, cl = eng.clearance(r.phi)
    c2 = min(cr.min(), cl.min())
    assert r.band <= 1e-4
    assert abs(r.min_clearance[0] - c2) <= r.band, (r.min_clearance[0], c2, r.band)
    # flank by flank at every position where that flank is near contact: within the largest
    # band the default deflection allows (the engine's own rim model, a circle per pose, and
    # the rigid/rim split at the joint E add a few hundredths of a micron to the mesh band)
    for mesh, two_d in ((r.right[0], cr), (r.left[0], cl)):
        near = two_d < NEAR
        assert near.any()
        dev = np.abs(mesh - two_d)[near].max()
        assert dev <= 1e-4, dev


def test_nominal_section_equals_the_2d_engine(exact_analysis, nominal):
    _agree(exact_analysis, nominal)
    assert nominal.sources == {"flexspline": "built", "circular_spline": "built"}


def test_the_fast_path_equals_the_reference_path(exact_analysis, ref_parts):
    from gearcad.checks import parts_check as PC
    from gearcad.solids.dims import part_dims

    a = exact_analysis
    dims = part_dims(a.design, a)
    sec = PC.part_sections(a.design, ref_parts[0].wrapped, ref_parts[1].wrapped,
                           (dims.flexspline.r_root, dims.flexspline.r_tip),
                           (a.cs.tip_radius, a.cs.root_radius), levels=(0.0,))
    f = (1.09,)
    fast = PC.check_sections(a.design, a.profile, sec, f, 5, method="fast")
    ref = PC.check_sections(a.design, a.profile, sec, f, 5, method="reference")
    assert np.abs(fast[0] - ref[0]).max() <= 1e-12
    assert np.abs(fast[1] - ref[1]).max() <= 1e-12
    assert fast[0].min() < 0                 # the interfering front section is in the sample


def _subset():
    from designs import random_designs

    every = corner_designs() + random_designs(4, seed=21)
    pick = np.random.default_rng(21).choice(len(every), 3, replace=False)
    return [every[i] for i in sorted(pick)]


SUBSET = _subset()          # seeded; all 16 in benchmarks/bench_parts_check.py


@pytest.mark.parametrize("design", SUBSET, ids=[d.name for d in SUBSET])
def test_nominal_section_equals_the_2d_engine_across_the_domain(design):
    from gearcad.core.analysis import analyze

    a = analyze(design, "exact", "envelope", 301)
    fs, cs = _build(a, rim_only=True)
    _agree(a, check_parts(a, fs, cs, levels=1, angles=ANGLES, coning=False))


def _write_step(shape, path):
    from build123d import Solid, export_step

    export_step(Solid(shape), str(path))
    return path


def test_a_turned_cs_from_step_changes_the_closing_flank(tmp_path, exact_analysis, ref_parts,
                                                         nominal):
    from build123d import Axis

    turned = ref_parts[1].rotate(Axis.Z, math.degrees(8e-5))
    path = _write_step(turned.wrapped, tmp_path / "cs_turned.step")
    cs = read_part(path, "circular_spline", exact_analysis)
    r = check_parts(exact_analysis, ref_parts[0], cs, levels=1, angles=ANGLES, coning=False,
                    sources={"circular_spline": str(path)})
    d_right = r.right.min() - nominal.right.min()
    d_left = r.left.min() - nominal.left.min()
    assert max(abs(d_right), abs(d_left)) > 1e-3, (d_right, d_left)
    assert d_right * d_left < 0           # one flank closes, the other opens


def test_exact_spline_cs_is_checked_on_its_spline_flank(exact_analysis, ref_parts, nominal):
    _, cs = _build(exact_analysis, exact_spline=True)
    r = check_parts(exact_analysis, ref_parts[0], cs, levels=1, angles=ANGLES, coning=False)
    dev = np.abs(r.both - nominal.both)
    assert dev.max() > 1e-5               # the spline flank is what is checked
    assert dev.max() <= exact_analysis.cs.flank_deviation + 2 * r.band + 1e-4


def test_reference_front_section_depth_equals_the_coning_stage(reference_design,
                                                                exact_analysis, ref_parts):
    from gearcad.checks.coning import coning_check, coning_factors

    r = check_parts(exact_analysis, *ref_parts, levels=(0.0,), angles=37)
    f = coning_factors(reference_design)
    two_d = coning_check(reference_design, exact_analysis.profile, exact_analysis.cs, f,
                         backlash_teeth=1)[0]
    assert r.factors[0] == pytest.approx(f[0])
    depth = max(0.0, -r.min_clearance[0])
    assert depth > 0.01
    assert abs(depth - two_d["max_penetration"]) <= 5e-4, (depth, two_d["max_penetration"])


def test_a_valid_but_wrong_step_is_refused_in_one_line(tmp_path, exact_analysis, ref_parts):
    from build123d import Pos

    off = ref_parts[1].moved(Pos(0.05, 0.0, 0.0))
    path = _write_step(off.wrapped, tmp_path / "cs_off_axis.step")
    with pytest.raises(DesignError) as e:
        read_part(path, "circular_spline", exact_analysis)
    assert "cs_off_axis.step" in str(e.value) and "\n" not in str(e.value)
    assert "axis" in str(e.value)
    from gearcad.core.analysis import analyze

    other = analyze(corner_designs()[2], "exact", "envelope", 301)
    _, cs_other = _build(other)
    path = _write_step(cs_other.wrapped, tmp_path / "cs_other.step")
    with pytest.raises(DesignError) as e:
        read_part(path, "circular_spline", exact_analysis)
    assert "cs_other.step" in str(e.value) and "\n" not in str(e.value)
