"""The contact test's golden-section refinement: the default number of steps gives the same
cover depths as the longer search (30 steps, the earlier default) to a tenth of a nanometre,
and the same contact verdict for every root."""

from __future__ import annotations

import numpy as np

from gearcad.core.conjugate import COVER_TOL, GOLDEN_ITERATIONS, max_depth, solve_roots
from gearcad.core.kinematics import make_kinematics
from gearcad.core.profile import ToothProfile


def test_default_refinement_matches_the_longer_search(reference_design):
    profile = ToothProfile.from_design(reference_design)
    kin = make_kinematics(reference_design, "exact")
    roots = solve_roots(reference_design, profile, profile.samples(401), kin=kin)
    assert GOLDEN_ITERATIONS < 30
    depth, _ = max_depth(kin, profile, roots.xy)
    longer, _ = max_depth(kin, profile, roots.xy, iters=30)
    covered = longer > COVER_TOL
    assert covered.any() and (~covered).any()
    assert np.array_equal(depth > COVER_TOL, covered)
    assert np.abs(depth - longer).max() < 1e-7
