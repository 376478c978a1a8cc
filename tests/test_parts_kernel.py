"""The compiled clearance of the mesh check (gearcad.core.kernels._parts_clearance) against
the numpy paths it replaces: the signed distance of a point to a polyline against the full
search of gearcad.checks.polyline_distance.signed_distance on seeded random polylines (with
repeated vertices, collinear runs and points on vertices), and the side clearances against
the reference block filter and the indexed search on the sections of built parts, over the
seeded designs of tests/designs.py. Both copies of the kernel are exercised: the compiled one
and the plain Python one it is compiled from."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcad.checks.polyline_distance import corner_signs, signed_distance
from gearcad.core import kernels


def _copies():
    out = [("python", kernels)]
    ns = kernels.compiled()
    if ns is not None:
        out.append(("compiled", ns))
    return out


COPIES = _copies()


def _random_polyline(rng, n):
    """A wiggly open polyline with a few repeated vertices and a collinear run."""
    t = np.sort(rng.uniform(0, 1, n))
    v = np.stack([t * 4 - 2, 0.3 * np.sin(9 * t) + 0.05 * rng.normal(size=n)], -1)
    k = rng.integers(1, n - 1, 3)
    v[k] = v[k - 1]                                    # zero-length segments
    j = int(rng.integers(2, n - 4))
    v[j + 1] = 0.5 * (v[j] + v[j + 2])                 # a vertex on its neighbours' chord
    return v


def _disks(ns, v, K):
    nb = (len(v) - 1 + K - 1) // K
    cx, cy, cr = np.empty(nb), np.empty(nb), np.empty(nb)
    ns._block_disks(v, K, cx, cy, cr)
    return cx, cy, cr


@pytest.mark.parametrize("name,ns", COPIES, ids=[c[0] for c in COPIES])
@pytest.mark.parametrize("K", [1, 3, 8])
def test_the_signed_distance_equals_the_full_search(name, ns, K):
    rng = np.random.default_rng(7 + K)
    for _ in range(12 if name == "compiled" else 3):
        v = _random_polyline(rng, int(rng.integers(12, 60)))
        sign = corner_signs(v)
        p = np.concatenate([rng.uniform(-2.5, 2.5, (80, 2)), v[::5] + 0.0,
                            v[::7] + 1e-9 * rng.normal(size=(len(v[::7]), 2))])
        want, seg = signed_distance(p[None], v)
        cx, cy, cr = _disks(ns, v, K)
        nb = len(cx)
        for i, (x, y) in enumerate(p):
            got, s = ns._polyline_signed(x, y, v, sign, K, cx, cy, cr, int(rng.integers(nb)))
            assert got == want[0, i], (i, got, want[0, i])
            assert s == seg[0, i]


@pytest.mark.parametrize("name,ns", COPIES, ids=[c[0] for c in COPIES])
def test_every_block_disk_holds_its_segments(name, ns):
    rng = np.random.default_rng(3)
    v = _random_polyline(rng, 41)
    for K in (1, 4, 7):
        cx, cy, cr = _disks(ns, v, K)
        for j in range(len(cx)):
            pts = v[j * K:min(len(v) - 1, j * K + K) + 1]
            d = np.hypot(pts[:, 0] - cx[j], pts[:, 1] - cy[j])
            assert d.max() <= cr[j] * (1 + 1e-15) + 1e-300
            # tight: some vertex lies on the disk's rim
            assert math.isclose(d.max(), cr[j], rel_tol=1e-12, abs_tol=1e-300)


@pytest.mark.parametrize("name,ns", COPIES, ids=[c[0] for c in COPIES])
def test_corner_signs_match(name, ns):
    rng = np.random.default_rng(5)
    v = _random_polyline(rng, 30)
    out = np.empty(len(v))
    ns._corner_signs(v, out)
    assert np.array_equal(out, corner_signs(v))


# ---------------------------------------------------------------------------------------------
# on the sections of built parts


def _sections(design, levels=(0.0,)):
    pytest.importorskip("build123d")
    from gearcad.checks import parts_check as PC
    from gearcad.core.analysis import analyze
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims

    a = analyze(design, "exact", "envelope", 301)
    dims = part_dims(design, a)
    fs = P.FlexsplineRim(a, dims.flexspline, check=False)
    cs = P.CircularSpline(a, dims.circular_spline)
    sec = PC.part_sections(design, fs.wrapped, cs.wrapped,
                           (dims.flexspline.r_root, dims.flexspline.r_tip),
                           (a.cs.tip_radius, a.cs.root_radius), levels=levels)
    return a, sec


def _designs():
    from designs import corner_designs, random_designs

    every = corner_designs() + random_designs(4, seed=21)
    pick = np.random.default_rng(33).choice(len(every), 2, replace=False)
    return [every[i] for i in sorted(pick)]


DESIGNS = _designs()


@pytest.mark.skipif(kernels.compiled() is None, reason="numba is not installed")
@pytest.mark.parametrize("design", DESIGNS, ids=[d.name for d in DESIGNS])
def test_the_compiled_clearance_equals_the_reference_path(design):
    """Compiled kernel, reference block filter and indexed search: the same clearances, on
    a front section with the coning factor of the reference's front (the teeth interfere
    there, so both signs are in the sample)."""
    from gearcad.checks import parts_check as PC

    a, sec = _sections(design)
    f = (1.09,)
    fast = PC.check_sections(a.design, a.profile, sec, f, 5, method="fast")
    ref = PC.check_sections(a.design, a.profile, sec, f, 5, method="reference")
    idx = PC.check_sections(a.design, a.profile, sec, f, 5, method="indexed")
    for k in (0, 1):
        # the compiled kernel works in S2 as the reference does: the same arithmetic
        assert np.abs(fast[k] - ref[k]).max() <= 1e-15, np.abs(fast[k] - ref[k]).max()
        # the indexed search measures the CS vertices in S1: rounding only
        assert np.abs(fast[k] - idx[k]).max() <= 1e-12
    assert min(fast[0].min(), fast[1].min()) < 0 < max(fast[0].max(), fast[1].max())


def test_an_unknown_method_is_refused():
    from gearcad.checks import parts_check as PC

    with pytest.raises(ValueError, match="method 'quick'"):
        PC.check_sections(None, None, None, (1.0,), method="quick")


# ---------------------------------------------------------------------------------------------
# the tooth axis of an FS section


def _tooth_arc(n: int, rng) -> np.ndarray:
    """A convex tooth tip: a circle arc about (0, 0) from the right (x > 0) over +y to the left
    (clockwise seen from +z), its vertices at random angles."""
    a = np.sort(rng.uniform(-1.0, 1.0, n))[::-1] + math.pi / 2
    return np.column_stack([np.cos(a), np.sin(a)]) * 2.0


@pytest.mark.parametrize("seed", range(6))
def test_a_vertex_at_rounding_distance_from_the_axis_becomes_the_axis_vertex(seed):
    """A tessellation vertex a rounding error away from the +y axis is moved onto it instead
    of getting a second vertex beside it (a segment of 1e-15 mm has a direction of pure noise:
    it turned the convex tip of a far-from-mesh tooth reflex, and a CS vertex 0.36 mm outside
    the tooth read as 0.36 mm inside). The sides still meet at one vertex on the axis, every
    corner of the convex tip stays convex, and the polyline is the same to 1e-9 mm."""
    from gearcad.checks.part_sections import SAME_POINT, split_at_axis

    rng = np.random.default_rng(seed)
    for offset in (1e-16, -1e-16, 3e-15, -2e-13, 5e-11, 0.0):
        line = _tooth_arc(41, rng)
        k = int(np.argmin(np.abs(line[:, 0])))
        line[k, 0] = offset                       # a vertex (almost) on the axis
        out = split_at_axis(line)
        seg = np.hypot(*np.diff(out, axis=0).T)
        assert seg.min() > SAME_POINT
        assert np.count_nonzero(out[:, 0] == 0.0) == 1
        inner = corner_signs(out)[1:-1]
        assert np.all(inner == inner[0]) and inner[0] != 0
        moved = np.hypot(*(out[np.abs(out[:, 0]) > 0] - line[np.abs(line[:, 0]) > SAME_POINT]).T)
        assert moved.max() == 0.0
    # a crossing far from any vertex is inserted, as before
    line = _tooth_arc(9, rng)
    line = line[np.abs(line[:, 0]) > 0.05]
    out = split_at_axis(line)
    assert len(out) == len(line) + 1 and np.count_nonzero(out[:, 0] == 0.0) == 1
