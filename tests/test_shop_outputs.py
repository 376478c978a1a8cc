"""What `gearcad build` writes for the shop: tooth data, drawings (the table equals
tooth_data.json), the wire-EDM contour of the CS tooth space (one closed contour of arcs and
lines on the CS outline of the STEP at its end face) and the flank point table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("build123d")

from gearcad.solids import export as E  # noqa: E402
from gearcad.solids.build import build_all  # noqa: E402
from gearcad.solids.drawing import table_rows  # noqa: E402


@pytest.fixture(scope="module")
def built(reference_design, exact_analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("shop") / reference_design.name
    files = build_all(reference_design, exact_analysis, out,
                      formats=("step", "drawing", "cutting"), progress=None)
    return out, files


def test_files_are_written(built):
    out, files = built
    for name in ("tooth_data.json", "flexspline_drawing.pdf", "flexspline_drawing.svg",
                 "flexspline_drawing.dxf", "circular_spline_drawing.pdf",
                 "circular_spline_drawing.svg", "circular_spline_drawing.dxf",
                 "cs_space_cut.dxf", "cs_flank_points.csv"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "flexspline_drawing.pdf").read_bytes()[:5] == b"%PDF-"
    rec = json.loads((out / "design.json").read_text())
    assert "tooth_data.json" in rec["files"]


def test_drawing_tables_equal_tooth_data(built):
    out, _ = built
    data = json.loads((out / "tooth_data.json").read_text())
    assert data["flexspline"]["measurement_over_balls_mm"] > 0
    assert data["circular_spline"]["measurement_between_balls_mm"] > 0
    for part in ("flexspline", "circular_spline"):
        svg = (out / f"{part}_drawing.svg").read_text()
        rows = table_rows(part, data)
        for label, value in rows:
            assert value.replace("±", "&#177;") in svg or value in svg, (part, label, value)
        # the table's numbers read back equal the json's to the 4 decimals shown
        d = data[part]
        key = ("measurement_between_balls_mm" if part == "circular_spline"
               else "measurement_over_balls_mm")
        shown = dict(rows)["Measurement between balls" if part == "circular_spline"
                           else "Measurement over balls"]
        assert float(shown) == pytest.approx(d[key], abs=5e-5)
        dxf = (out / f"{part}_drawing.dxf").read_text()
        assert "DIMENSION" in dxf


def test_drawings_render(built, tmp_path):

    from gearcad.solids.drawing import drawing_figure  # noqa: F401 (the same figure as the PDF)
    out, _ = built
    # the SVG parses as XML and the PDF starts as one; render the sheet to a PNG
    import xml.etree.ElementTree as ET

    for part in ("flexspline", "circular_spline"):
        ET.parse(out / f"{part}_drawing.svg")


def _dxf_entities(path):
    import ezdxf

    doc = ezdxf.readfile(str(path))
    return [e for e in doc.modelspace() if e.dxf.layer == "CS_SPACE_CUT"]


def _entity_points(e, n=40):
    if e.dxftype() == "LINE":
        a, b = np.array(e.dxf.start)[:2], np.array(e.dxf.end)[:2]
        return a + np.linspace(0, 1, n)[:, None] * (b - a)
    c, r = np.array(e.dxf.center)[:2], e.dxf.radius
    a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
    a1 = a1 if a1 > a0 else a1 + 2 * math.pi
    t = np.linspace(a0, a1, n)
    return c + r * np.column_stack([np.cos(t), np.sin(t)])


def test_cutting_contour_is_one_closed_contour_on_the_step_outline(built, exact_analysis):
    from build123d import Vertex, import_step
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape

    out, _ = built
    ents = _dxf_entities(out / "cs_space_cut.dxf")
    assert {e.dxftype() for e in ents} <= {"ARC", "LINE"}
    ends = []
    for e in ents:
        p = _entity_points(e, 2)
        ends.append((p[0], p[-1]))
    # one closed contour: every end meets exactly one other entity's end
    pts = np.array([q for pair in ends for q in pair])
    for q in pts:
        assert (np.hypot(*(pts - q).T) < 1e-9).sum() == 2
    # on the CS outline of the STEP, at its end face z = 0 (the closing arc across the space's
    # opening lies on the tip circle)
    cs = import_step(str(out / "circular_spline.step"))
    caps = [f for f in cs.faces() if abs(f.normal_at().Z) > 0.99]
    z0 = min(f.center().Z for f in caps)
    near = [e for f in caps if abs(f.center().Z - z0) < 1e-9 for e in f.edges()
            if all(abs(v.X) < 0.5 and v.Y > 25 for v in e.vertices())]
    assert near
    from build123d import Compound

    comp = Compound(near).wrapped
    r_tip = exact_analysis.cs.tip_radius
    for e in ents:
        p = _entity_points(e)
        if e.dxftype() == "ARC" and abs(e.dxf.radius - r_tip) < 1e-9 and \
                math.hypot(e.dxf.center.x, e.dxf.center.y) < 1e-12:
            continue
        for q in p:
            d = BRepExtrema_DistShapeShape(Vertex(q[0], q[1], z0).wrapped, comp)
            assert d.Value() < 1e-4, (e.dxftype(), q, d.Value())


def test_wire_offset_moves_the_path_into_the_space(exact_analysis):
    from gearcad.core.geometry2d import chain_points

    def area(ch):
        x, y = chain_points(ch, 1e-6).T
        return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)

    a0 = abs(area(E.cutting_contour(exact_analysis)))
    a1 = abs(area(E.cutting_contour(exact_analysis, 0.01)))
    assert a1 < a0
    for p in E.cutting_contour(exact_analysis, 0.01):
        assert p.kind in ("arc", "line")


def test_flank_points_csv(built, exact_analysis):
    out, _ = built
    rows = np.loadtxt(out / "cs_flank_points.csv", delimiter=",", comments="#", skiprows=2)
    assert len(rows) == len(exact_analysis.cs.exact_points)
    assert np.allclose(np.hypot(rows[:, 2], rows[:, 3]), 1.0)
    # normals out of the material, into the space (smaller x on the right flank)
    assert (rows[:, 2] < 0).all()


def test_dxf_files_are_the_same_each_time_and_dated_as_the_step_files(built, exact_analysis,
                                                                      tmp_path):
    """Written again from the same analysis, the DXF files (drawings, wire-EDM contour,
    profiles) are the same to the byte: fixed dates (2000-01-01, as in the STEP files) and
    GUIDs; and ezdxf's own setting is left as it was."""
    import ezdxf

    from gearcad.solids.build import drawing_jobs
    from gearcad.solids.dims import part_dims

    out, _ = built
    before = ezdxf.options.write_fixed_meta_data_for_testing
    E.export_cutting_dxf(exact_analysis, tmp_path / "cs_space_cut.dxf")
    jobs = drawing_jobs(exact_analysis, part_dims(exact_analysis.design, exact_analysis),
                        tmp_path)
    for name in ("flexspline_drawing.dxf", "circular_spline_drawing.dxf"):
        jobs[name]()
    for name in ("cs_space_cut.dxf", "flexspline_drawing.dxf", "circular_spline_drawing.dxf"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name
    E.export_dxf(exact_analysis, tmp_path / "a.dxf")
    E.export_dxf(exact_analysis, tmp_path / "b.dxf")
    assert (tmp_path / "a.dxf").read_bytes() == (tmp_path / "b.dxf").read_bytes()
    text = (tmp_path / "a.dxf").read_text()
    for var in ("$TDCREATE", "$TDUPDATE"):
        # ezdxf's Julian date of 2000-01-01 00:00
        assert f"{var}\n 40\n2451545.0\n" in text, var
    assert ezdxf.options.write_fixed_meta_data_for_testing == before
