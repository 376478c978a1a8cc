"""The contact test's golden-section refinement: the default number of steps gives the same
cover depths as the longer search (30 steps, the earlier default) to a tenth of a nanometre,
and the same contact verdict for every root."""

from __future__ import annotations

import numpy as np
import pytest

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


def _designs():
    from designs import corner_designs

    c = corner_designs()
    return [(c[i], pr) for i, pr in ((0, "exact"), (2, "exact"), (6, "exact"), (10, "exact"),
                                     (11, "approximate"))]


@pytest.mark.parametrize("design,principle", _designs(),
                         ids=[f"{d.name}-{p}" for d, p in _designs()])
def test_fast_contact_test_equals_the_exhaustive_one(design, principle):
    """Box bounds for far poses, the averaged Lipschitz bound and the interpolated poses
    inside a cell change no depth beyond rounding, and no contact verdict, on designs across
    the domain (three lobes, the ellipse model, kappa 0.9 to 1.3, both principles)."""
    profile = ToothProfile.from_design(design)
    kin = make_kinematics(design, principle)
    roots = solve_roots(design, profile, profile.samples(201), principle, kin=kin)
    fast, t_fast = max_depth(kin, profile, roots.xy)
    slow, t_slow = max_depth(kin, profile, roots.xy, fast=False)
    assert (slow > COVER_TOL).any()
    assert np.array_equal(fast > COVER_TOL, slow > COVER_TOL)
    assert np.abs(fast - slow).max() < 1e-6           # 1 nm
