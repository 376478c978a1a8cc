"""2D and 3D agree on every design of the test set: the designs the 2D engine is checked
against the brute force on (domain corners and seeded random designs), at the default
tessellation, with no disagreement left unexplained."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("trimesh")
pytest.importorskip("fcl")

from designs import corner_designs, random_designs  # noqa: E402

from gearcad.checks.clearance import ClearanceEngine  # noqa: E402
from gearcad.checks.interference_3d import DEFAULT_TOL, check_3d  # noqa: E402
from gearcad.core.analysis import analyze  # noqa: E402
from gearcad.core.kinematics import make_kinematics  # noqa: E402

DESIGNS = corner_designs() + random_designs(4, seed=21)


@pytest.mark.parametrize("design", DESIGNS, ids=[d.name for d in DESIGNS])
def test_2d_and_3d_agree(design):
    a = analyze(design, "exact", "envelope", 301)
    eng = ClearanceEngine(a.profile, a.cs, make_kinematics(design, "exact"))
    r = check_3d(eng, angles=13, tol=DEFAULT_TOL)
    c2, c3, hit, band = r["clearance_2d"], r["clearance_3d"], r["collide_3d"], r["band"]
    assert r["pairs"] > 0
    assert r["unexplained"] == 0, r["agreement"]
    # a verdict difference only where the exact clearance lies inside the tessellation band
    assert not np.any(hit & (c2 > band)) and not np.any(~hit & (c2 < -band))
    clear = ~hit & (c2 >= 0)
    if clear.any():
        assert np.abs(c3 - c2)[clear].max() <= band + 1e-9
