"""Meshing verdicts that hold across the design domain: the 2D engine against an independent
brute force (tests/brute_force.py) on designs at the corners of the domain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brute_force import cs_polygon, side_clearances
from designs import corner_designs
from gearcad.checks.clearance import ClearanceEngine, sweep
from gearcad.core.analysis import analyze
from gearcad.core.kinematics import make_kinematics

CORNERS = corner_designs()


def tolerance(c: float) -> float:
    """0.3 um, or 2 % where deeper than 5 um."""
    return max(3e-4, 0.02 * abs(c)) if c < -5e-3 else 3e-4


@pytest.mark.parametrize("design", CORNERS, ids=[d.name for d in CORNERS])
def test_engine_matches_brute_force(design):
    """Minimum clearance within 0.3 um (2 % deeper than 5 um), at the same tooth position and
    side; and nowhere over the lobe does the brute force find a worse position."""
    a = analyze(design, "exact", "envelope", 301)
    kin = make_kinematics(design, "exact")
    eng = ClearanceEngine(a.profile, a.cs, kin)
    sw = sweep(eng, 31)
    both = sw.both
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    phi_w, c_w = float(sw.phi[k]), float(both[k])
    side_w = 0 if sw.right[k] <= sw.left[k] else 1
    poly = cs_polygon(a.cs)
    br = side_clearances(kin, a.profile, a.cs, phi_w, cs_poly=poly)
    assert br[side_w] == pytest.approx(c_w, abs=tolerance(c_w)), (phi_w, br, c_w)
    if abs(br[0] - br[1]) > 2 * tolerance(c_w):
        assert int(np.argmin(br)) == side_w
    # a scan of the engagement zone: the engine agrees where it matters, and the brute force
    # finds no position worse than the engine's worst
    half = math.pi / design.lobes
    phis = np.concatenate([np.linspace(-half * 0.6, half * 0.6, 17),
                           phi_w + np.linspace(-0.02, 0.02, 5)])
    right, left = eng.clearance(phis)
    for phi, er, el in zip(phis, right, left):
        b = side_clearances(kin, a.profile, a.cs, float(phi), cs_poly=poly)
        for e, bb in ((er, b[0]), (el, b[1])):
            if min(e, bb) < 0.02:
                assert e == pytest.approx(bb, abs=tolerance(min(e, bb))), (phi, e, bb)
        assert min(b) >= c_w - tolerance(c_w)
