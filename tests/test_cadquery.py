"""CadQuery interop: the parts as ``cadquery.Workplane`` objects over the same OCCT shapes.

Runs in the environment of the ``cadquery`` extra (CadQuery and build123d on one OCP); skipped
where CadQuery is not installed.
"""

from __future__ import annotations

import pytest

cq = pytest.importorskip("cadquery")


@pytest.fixture(scope="module")
def parts(exact_analysis):
    import gearcad

    return gearcad.build(exact_analysis)


def test_circular_spline_workplane_has_the_build123d_volume(parts):
    wp = parts.to_cadquery()
    assert set(wp) == {"flexspline", "circular_spline", "wave_generator"}
    for name, w in wp.items():
        assert isinstance(w, cq.Workplane)
        shape = w.val()
        assert shape.isValid(), name
        assert shape.Volume() == pytest.approx(getattr(parts, name).volume, rel=1e-9), name


def test_workplane_operations_see_the_teeth(parts, reference_design):
    """A CadQuery operation on the CS: the faces of the ring are the build123d faces."""
    cs = parts.to_cadquery()["circular_spline"]
    assert cs.faces().size() == len(parts.circular_spline.shape.faces())
    bb = cs.val().BoundingBox()
    assert bb.xlen == pytest.approx(parts.dims.circular_spline.outer_diameter, rel=1e-6)
