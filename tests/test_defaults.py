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
