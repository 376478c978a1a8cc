"""Exact 2D primitives: closed-form distances against dense sampling; the CS space chain closes
into a ring."""

import math

import numpy as np
import pytest

from gearcad.core.geometry2d import Arc, Line, chain_gaps, chain_points, rotate_chain


def test_arc_distance_against_sampling():
    rng = np.random.default_rng(5)
    arc = Arc((0.3, 1.0), 0.6, (0.3 + 0.6 * math.cos(0.2), 1.0 + 0.6 * math.sin(0.2)),
              (0.3 + 0.6 * math.cos(1.4), 1.0 + 0.6 * math.sin(1.4)))
    pts = rng.uniform(-1, 2, (400, 2))
    dense = arc.points(chord_tol=1e-9)
    brute = np.min(np.hypot(pts[:, None, 0] - dense[None, :, 0],
                            pts[:, None, 1] - dense[None, :, 1]), axis=1)
    assert np.max(np.abs(arc.distance(pts) - brute)) < 1e-6
    assert math.hypot(*np.subtract(arc.mid, arc.center)) == pytest.approx(0.6)
    assert arc.length == pytest.approx(0.6 * 1.2)


def test_line_and_transforms():
    ln = Line((0.0, 0.0), (1.0, 0.0))
    assert ln.distance(np.array([[0.5, 2.0], [2.0, 0.0], [-3.0, 4.0]])) == pytest.approx(
        [2.0, 1.0, 5.0])
    r = ln.rotated(math.pi / 2)          # clockwise: (1, 0) -> (0, -1)
    assert r.end == pytest.approx((0.0, -1.0), abs=1e-15)
    assert ln.mirrored().end == (-1.0, 0.0)


def test_cs_space_chain_closes_into_a_ring(exact_analysis):
    cs = exact_analysis.cs
    one = cs.space_chain()
    ring = [p for k in range(cs.z2) for p in rotate_chain(one, k * cs.tooth_space_angle)]
    gap, kink = chain_gaps(ring, closed=True)
    assert gap < 1e-12
    # flank joints are smooth (the common-tangent bridge is G1); the corners at the root and
    # tip circles are real corners
    fl_gap, fl_kink = chain_gaps(cs.flank_chain(), closed=False)
    assert fl_gap < 1e-12 and fl_kink < 1e-9
    assert kink > 0.1
    pts = chain_points(ring, 1e-3)
    area = 0.5 * abs(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - pts[:, 1] * np.roll(pts[:, 0], -1)))
    assert math.pi * cs.tip_radius**2 < area < math.pi * cs.root_radius**2
