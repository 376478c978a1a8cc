"""No in-domain design is refused by a default the program derives: 30 seeded designs across
the domain (tests/designs.py) all reach a check report, and the derived CS circles satisfy
their own checks with the stated margins."""

from __future__ import annotations

import pytest

from designs import random_designs
from gearcad.checks import pipeline
from gearcad.checks.settings import resolve_settings
from gearcad.core.analysis import TIP_MARGIN

DESIGNS = random_designs(30, seed=11)


def test_the_sample_spans_the_domain():
    assert {d.lobes for d in DESIGNS} == {2, 3}
    assert {d.model for d in DESIGNS} == {"cosine", "ellipse"}
    assert min(d.z1 for d in DESIGNS) < 100 and max(d.z1 for d in DESIGNS) > 250


@pytest.mark.parametrize("design", DESIGNS, ids=[d.name for d in DESIGNS])
def test_defaults_never_refuse(design):
    s = resolve_settings(design, "exact", False, 201, False, angles=7, backlash_teeth=1)
    ctx = pipeline.run_stages(pipeline.prepare(design, s, None, progress=None))
    report = pipeline.report_dict(ctx)
    assert report["summary"]["verdict"] in ("meshes", "interferes")
    cs = ctx.analysis.cs
    # the tip circle clears the FS root path (rim and flank-rim joint) by the stated margin,
    # the root circle clears the FS tip path by the root clearance
    assert cs.tip_radius >= cs.fs_root_path_radius + TIP_MARGIN * design.module - 1e-12
    assert cs.root_radius == pytest.approx(cs.fs_tip_path_radius + design.root_clearance)
    assert cs.tip_radius < cs.root_radius


@pytest.mark.parametrize("design", random_designs(3, seed=5), ids=lambda d: d.name)
def test_the_coning_model_sees_the_face_width_and_length_the_solids_are_built_with(design):
    """One set of part defaults: the coning sections are placed on the flexspline the solid
    layer builds (a template without ``face_width`` and ``length``, and one with them)."""
    from gearcad.checks.coning import coning_factors
    from gearcad.core.profile import ToothProfile
    from gearcad.solids.dims import flexspline_dims

    for parts in ({}, {"face_width": 0.07 * 2 * design.r_p1, "length": 0.7 * 2 * design.r_p1}):
        d = design.replace(flexspline=parts) if parts else design
        fs = flexspline_dims(d, ToothProfile.from_design(d))
        L, b = fs.length, fs.face_width
        assert coning_factors(d) == pytest.approx((L / (L - b / 2), 1.0, (L - b) / (L - b / 2)),
                                                  rel=1e-15)
