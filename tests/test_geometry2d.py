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


# ---------------------------------------------------------------------------------------------
# the shared primitives: frame change, point-segment and point-arc distance


def test_frame_change_round_trips_and_matches_the_rotation_matrix():
    from gearcad.core.geometry2d import rotate, s1_to_s2, s2_to_s1

    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(2, 50))
    psi, ox, oy = rng.normal(size=(3, 50))
    X, Y = s1_to_s2(x, y, psi, ox, oy)
    # clockwise by psi: the matrix [[c, s], [-s, c]] of docs/theory.md section 3
    assert np.allclose(X, np.cos(psi) * x + np.sin(psi) * y + ox, atol=1e-15)
    assert np.allclose(Y, -np.sin(psi) * x + np.cos(psi) * y + oy, atol=1e-15)
    bx, by = s2_to_s1(X, Y, psi, ox, oy)
    assert np.max(np.abs(bx - x)) < 1e-14 and np.max(np.abs(by - y)) < 1e-14
    # a quarter turn clockwise takes +y to +x
    qx, qy = rotate(0.0, 1.0, math.pi / 2)
    assert abs(qx - 1.0) < 1e-15 and abs(qy) < 1e-15


@pytest.mark.parametrize("seed", range(6))
def test_arc_and_segment_distance_equal_dense_sampling(seed):
    """Closed forms against the nearest of 20,001 points along the primitive."""
    from gearcad.core.geometry2d import arc_distance, segment_distance

    rng = np.random.default_rng(seed)
    c = rng.normal(size=2)
    r = rng.uniform(0.2, 2.0)
    a0 = rng.uniform(-math.pi, math.pi)
    sweep = rng.uniform(0.1, 3.0) * rng.choice([-1.0, 1.0])
    t = a0 + np.linspace(0.0, sweep, 20_001)
    dense = c + r * np.column_stack([np.cos(t), np.sin(t)])
    pts = c + rng.normal(scale=1.5 * r, size=(100, 2))
    sd = dense[0] - c
    ed = dense[-1] - c
    got = arc_distance(pts[:, 0], pts[:, 1], c[0], c[1], r, sd, ed, math.copysign(1.0, sweep))
    want = np.min(np.hypot(pts[:, None, 0] - dense[None, :, 0],
                           pts[:, None, 1] - dense[None, :, 1]), axis=1)
    step = r * abs(sweep) / 20_000
    assert np.all(got <= want + 1e-12) and np.all(want - got <= step ** 2 / (8 * r) + step)
    # the Arc object gives the same numbers
    arc = Arc(tuple(c), r, tuple(dense[0]), tuple(dense[-1]))
    assert np.max(np.abs(arc.distance(pts) - got)) < 1e-14
    a, b = rng.normal(size=(2, 2))
    u = np.linspace(0.0, 1.0, 20_001)[:, None]
    seg = a + u * (b - a)
    got = segment_distance(pts[:, 0], pts[:, 1], a, b)
    want = np.min(np.hypot(pts[:, None, 0] - seg[None, :, 0],
                           pts[:, None, 1] - seg[None, :, 1]), axis=1)
    assert np.all(got <= want + 1e-12) and np.all(want - got <= np.hypot(*(b - a)) / 20_000)
