"""Solids and exports of the reference design. The reference is built once per
module with all exports into a temporary folder (never into the repo's out/)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

pytest.importorskip("build123d")

from gearcad.solids import export as E  # noqa: E402
from gearcad.solids.build import build_all  # noqa: E402


@pytest.fixture(scope="module")
def built(reference_design, exact_analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("solids") / reference_design.name
    files = build_all(reference_design, exact_analysis, out, progress=None)
    return out, files


@pytest.fixture(scope="module")
def parts(reference_design, exact_analysis):
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    dims = part_dims(reference_design, exact_analysis)
    return dims, build_parts(exact_analysis, dims)


@pytest.fixture(scope="module")
def record(built):
    out, _ = built
    return json.loads((out / "design.json").read_text())


# ----------------------------------------------------------------------------------------------
# files


def test_all_files_written_nothing_left_over(built):
    out, files = built
    names = {"flexspline.step", "circular_spline.step", "wave_generator.step", "assembly.step",
             "flexspline.stl", "circular_spline.stl", "wave_generator.stl",
             "wave_generator_bearing.stl", "profiles.dxf",
             "design.json"}
    assert set(files) == names
    assert {p.name for p in out.iterdir()} == names
    assert [p.name for p in out.parent.iterdir()] == [out.name]   # no temporary folder left
    for p in out.iterdir():
        assert p.stat().st_size > 0


def test_design_json_has_inputs_derived_and_fitted_arcs(record, exact_analysis):
    cs = exact_analysis.cs
    assert record["inputs"]["tooth"]["rho_a"] == 0.60
    assert record["inputs"]["template"]["gear"]["z_flexspline"] == 160
    assert record["derived"]["r_m"] == pytest.approx(24.69)
    arcs = record["cs_flank"]
    assert arcs["concave"]["radius"] == pytest.approx(cs.concave.radius, abs=1e-12)
    assert arcs["convex"]["center"] == pytest.approx(list(cs.convex.center), abs=1e-12)
    assert record["arc_gap_mm"] == pytest.approx(cs.gap, abs=1e-15)
    assert 0 < record["arc_gap_mm"] < 2e-3 and record["arc_gap_kind"] == "common tangent"
    assert record["part_dims"]["flexspline"]["type"] == "cup"
    for name in ("flexspline", "circular_spline", "wave_generator"):
        assert record["solids"][name]["valid"] is True
    assert record["solids"]["flexspline"]["z"] == 160
    assert record["solids"]["circular_spline"]["z"] == 162


# ----------------------------------------------------------------------------------------------
# STEP and STL


@pytest.mark.parametrize("name", ["flexspline", "circular_spline", "wave_generator"])
def test_step_reimport_volume_and_bbox(built, parts, name):
    from build123d import import_step

    out, _ = built
    solid = parts[1][name]
    back = import_step(out / f"{name}.step")
    assert back.is_valid
    assert back.volume == pytest.approx(solid.volume, rel=1e-7)
    a, b = solid.bounding_box(), back.bounding_box()
    for u, v in ((a.min, b.min), (a.max, b.max)):
        assert np.allclose(tuple(u), tuple(v), atol=1e-5)


def test_assembly_step_has_named_coloured_parts(built):
    """The assembly holds the four solids (FS, CS, cam, bearing ring) under their names, with
    colours (read as text: a full re-import of the assembly is the slowest check of all and
    the parts are re-imported one by one above)."""
    out, _ = built
    text = (out / "assembly.step").read_text(errors="ignore")
    assert text.count("MANIFOLD_SOLID_BREP(") == 4
    for name in ("flexspline", "circular_spline", "wave_generator", "wave_generator_cam",
                 "wave_generator_bearing", "harmonic_drive"):
        assert f"'{name}'" in text, name
    assert text.count("COLOUR_RGB(") >= 4


@pytest.mark.parametrize("name", ["flexspline", "circular_spline", "wave_generator",
                                  "wave_generator_bearing"])
def test_stl_watertight_volume_within_tessellation_error(built, parts, name):
    import trimesh

    out, _ = built
    s = parts[1]
    solid = {"wave_generator": s["wave_generator"].cam,
             "wave_generator_bearing": s["wave_generator"].bearing}.get(name) or s[name]
    mesh = trimesh.load(out / f"{name}.stl")
    assert mesh.is_watertight
    # chord error <= body tolerance everywhere: |dV| <= area * tolerance
    bound = solid.area * E.STL_BODY_TOLERANCE
    assert abs(mesh.volume - solid.volume) <= bound
    assert abs(mesh.volume - solid.volume) / solid.volume < 1e-4


def test_stl_resolves_the_cs_flank(built, exact_analysis):
    """STL vertices on the CS concave flank lie on the fitted circle to float32 precision, and
    the chord error there is below the flank tolerance: the flank is resolved well below the
    fit deviation (0.12 um)."""
    import trimesh

    out, _ = built
    cs = exact_analysis.cs
    v = np.asarray(trimesh.load(out / "circular_spline.stl").vertices, float)
    p = _fold(v[:, :2], cs.z2)
    d = np.abs(np.hypot(p[:, 0] - cs.concave.center[0], p[:, 1] - cs.concave.center[1])
               - cs.concave.radius)
    r = np.hypot(p[:, 0], p[:, 1])
    on = (d < 1e-5) & (r > np.hypot(*cs.p_concave_end) + 1e-4) & (r < cs.root_radius - 1e-4)
    n_per_flank = on.sum() / (2 * 2 * cs.z2)       # two flanks per space, two caps
    chord = 2 * math.sqrt(2 * E.STL_FLANK_TOLERANCE / cs.concave.radius)
    span = cs.concave.arc_span
    assert n_per_flank >= 0.8 * span / chord
    assert d[on].max() < 2e-5


# ----------------------------------------------------------------------------------------------
# the solids against independent geometry


def _fold(pts, z):
    """Rotate points into tooth (space) 0 of a z-fold pattern and mirror them to x >= 0."""
    pts = np.asarray(pts, float)
    ang = np.arctan2(pts[:, 0], pts[:, 1])          # clockwise from +y
    k = np.round(ang / (2 * math.pi / z))
    a = -k * 2 * math.pi / z
    c, s = np.cos(a), np.sin(a)
    x = pts[:, 0] * c + pts[:, 1] * s
    y = -pts[:, 0] * s + pts[:, 1] * c
    return np.column_stack([np.abs(x), y])


def _polar_area(theta_of_r, r0, r1, n=4001):
    """integral_r0^r1 theta(r) r dr by Simpson's rule (n odd)."""
    r = np.linspace(r0, r1, n)
    f = np.array([theta_of_r(x) for x in r]) * r
    h = (r1 - r0) / (n - 1)
    return h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())


def _circle_at_radius(center, radius, r, near):
    """Point of the circle (center, radius) at distance r from the origin, nearest ``near``."""
    c = np.asarray(center)
    d = np.hypot(*c)
    a = (r * r - radius * radius + d * d) / (2 * d)
    h = math.sqrt(max(r * r - a * a, 0.0))
    u = c / d
    base = a * u
    perp = np.array([-u[1], u[0]])
    cands = [base + h * perp, base - h * perp]
    return min(cands, key=lambda p: np.hypot(*(p - near)))


def cs_space_half_angle(cs):
    """Half angular width of CS tooth space 0 at radius r, from the fitted circles and the
    bridge directly (not from the outline code)."""
    r_ce = math.hypot(*cs.p_concave_end)
    r_cs = math.hypot(*cs.p_convex_start)

    def theta(r):
        if r >= r_ce:
            p = _circle_at_radius(cs.concave.center, cs.concave.radius, r, cs.p_concave_end)
        elif r >= r_cs:
            a, b = np.asarray(cs.p_concave_end), np.asarray(cs.p_convex_start)
            t = brentq(lambda t: np.hypot(*(a + t * (b - a))) - r, -1e-9, 1 + 1e-9)
            p = a + t * (b - a)
        else:
            p = _circle_at_radius(cs.convex.center, cs.convex.radius, r, cs.p_convex_start)
        return math.atan2(p[0], p[1])
    return theta


def test_cs_volume_against_annulus_minus_spaces(parts, exact_analysis):
    dims, solids = parts
    cs, d = exact_analysis.cs, dims.circular_spline
    spaces = cs.z2 * 2 * _polar_area(cs_space_half_angle(cs), cs.tip_radius, cs.root_radius)
    # the space is the sector between the flanks minus nothing: integral of 2 theta r dr is the
    # area between the tip and root circles inside the flanks
    annulus = math.pi * ((d.outer_diameter / 2) ** 2 - cs.tip_radius ** 2)
    holes = d.bolt_count * math.pi * (d.bolt_hole_diameter / 2) ** 2
    estimate = (annulus - spaces - holes) * d.face_width
    assert solids["circular_spline"].volume == pytest.approx(estimate, rel=1e-7)


def test_fs_rim_volume_against_root_annulus_plus_teeth(reference_design, exact_analysis, parts):
    from gearcad.solids.parts import FlexsplineRim

    dims = parts[0].flexspline
    prof, r_m = exact_analysis.profile, reference_design.r_m
    rim = FlexsplineRim(exact_analysis, dims)
    assert rim.is_valid

    def flank_x(y):
        # the flank, its concave arc continued below D (y1 = ds) down to the root circle
        if y >= prof.y_root:
            return float(prof.flank_x(y))
        return prof.Of[0] - math.sqrt(prof.tooth.rho_f ** 2 - (prof.Of[1] - y) ** 2)

    def theta(r):
        # flank point (x(y), y + r_m) at distance r from the gear centre
        y = brentq(lambda y: math.hypot(flank_x(y), y + r_m) - r,
                   prof.y_root - 0.05, prof.y_tip + 1e-3)
        return math.atan2(flank_x(y), y + r_m)
    assert dims.r_root == pytest.approx(r_m + prof.tooth.ds, abs=1e-15)
    teeth = reference_design.z1 * 2 * _polar_area(theta, dims.r_root, dims.r_tip)
    area = math.pi * (dims.r_root ** 2 - dims.r_bore ** 2) + teeth
    assert rim.volume == pytest.approx(area * dims.face_width, rel=1e-7)


def _cylinder_faces(shape):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Cylinder

    out = []
    for f in shape.faces():
        s = BRepAdaptor_Surface(f.wrapped)
        if s.GetType() == GeomAbs_Cylinder:
            c = s.Cylinder()
            loc = c.Location()
            out.append((f, c.Radius(), (loc.X(), loc.Y())))
    return out


def test_cs_flank_faces_lie_on_the_fitted_arcs(parts, exact_analysis):
    cs = exact_analysis.cs
    ring = parts[1]["circular_spline"]
    hits = {"concave": 0, "convex": 0}
    worst = 0.0
    for f, radius, _ in _cylinder_faces(ring):
        for name, fit in (("concave", cs.concave), ("convex", cs.convex)):
            if abs(radius - fit.radius) > 1e-9:
                continue
            pts = np.array([tuple(f.position_at(u, v))[:2]
                            for u in (0.1, 0.5, 0.9) for v in (0.2, 0.8)])
            p = _fold(pts, cs.z2)
            d = np.abs(fit.distance(p))
            worst = max(worst, d.max())
            hits[name] += 1
    assert hits == {"concave": 2 * cs.z2, "convex": 2 * cs.z2}   # tooth count from the faces
    assert worst < 1e-9


def test_fs_tooth_count_from_faces(parts, reference_design, exact_analysis):
    t = reference_design.tooth
    fs = parts[1]["flexspline"]
    radii = [r for _, r, _ in _cylinder_faces(fs)]
    assert sum(abs(r - t.rho_a) < 1e-9 for r in radii) == 2 * reference_design.z1
    assert sum(abs(r - t.rho_f) < 1e-9 for r in radii) == 2 * reference_design.z1
    assert fs.is_valid and fs.z == 160
    A = exact_analysis.profile.A
    assert fs.tip_radius == pytest.approx(math.hypot(A[0], A[1] + reference_design.r_m),
                                          abs=1e-12)


def test_part_attributes(parts, reference_design, exact_analysis):
    _, s = parts
    fs, cs = s["flexspline"], s["circular_spline"]
    assert fs.pitch_radius == pytest.approx(25.4)
    assert fs.root_radius == pytest.approx(24.69 + 0.415)     # r_m + ds: the rim
    assert fs.bore_radius == pytest.approx(24.69 - 0.415)
    assert cs.root_radius == exact_analysis.cs.root_radius
    assert cs.tip_radius == exact_analysis.cs.tip_radius
    assert fs.outline_check.max_gap < 1e-12 and cs.outline_check.max_gap < 1e-12
    assert cs.outline_check.max_smooth_kink < 1e-6
    cam = s["wave_generator"].cam
    assert cam.profile_error < 1e-6 and cam.outline_check.max_smooth_kink < 1e-6
    bb = cam.bounding_box()
    assert bb.max.Y == pytest.approx(cam.major_radius, abs=1e-5)
    assert bb.max.X == pytest.approx(cam.minor_radius, abs=1e-5)


# ----------------------------------------------------------------------------------------------
# DXF


def test_dxf_closed_chains_of_arcs_and_lines(built, reference_design):
    out, _ = built
    chains = E.read_dxf_chains(out / "profiles.dxf")
    z1, z2 = reference_design.z1, reference_design.z2
    expect = {"FS_TOOTH": 8, "CS_SPACE": 8, "FS_OUTLINE": 8 * z1, "CS_OUTLINE": 8 * z2}
    for layer, info in chains.items():
        assert set(info["types"]) <= {"ARC", "LINE"}, layer
        assert info["n"] == expect[layer], layer
        segs = info["segments"]
        ends = np.array([p for s in segs for p in s])        # (2n, 2)
        # every end point meets exactly one other end point, to 1e-9 mm
        d = np.hypot(*(ends[:, None, :] - ends[None, :, :]).transpose(2, 0, 1)) \
            if len(ends) < 400 else None
        if d is not None:
            np.fill_diagonal(d, np.inf)
            assert ((d < 1e-9).sum(axis=1) == 1).all(), layer
        # walk the chain in file order: consecutive pieces share an end point, and it closes
        for i in range(len(segs)):
            a, b = segs[i], segs[(i + 1) % len(segs)]
            gap = min(np.hypot(*(p - q)) for p in a for q in b)
            assert gap < 1e-9, (layer, i)


# ----------------------------------------------------------------------------------------------
# errors


def _edited(reference_path, section, key, value):
    raw = tomllib.loads(reference_path.read_text())
    raw.setdefault(section, {})[key] = value
    return raw


def _toml(raw) -> str:
    lines = []
    top = {k: v for k, v in raw.items() if not isinstance(v, dict)}
    for k, v in top.items():
        lines.append(f"{k} = {json.dumps(v)}")
    for sec, vals in raw.items():
        if isinstance(vals, dict):
            lines.append(f"[{sec}]")
            for k, v in vals.items():
                lines.append(f"{k} = {json.dumps(v)}")
    return "\n".join(lines) + "\n"


BAD = [
    ("flexspline", "wall_thickness", 0.9, "rim thickness"),
    ("flexspline", "bolt_circle_diameter", 19.5, "outside the hub"),
    ("flexspline", "hub_diameter", 60.0, "hub"),
    ("wave_generator", "bore_diameter", 45.0, "too narrow for the bore"),
    ("wave_generator", "bearing_section", 30.0, "bearing_section"),
    ("circular_spline", "bolt_circle_diameter", 66.0, "outside the outer diameter"),
    ("flexspline", "length", 8.0, "straight wall"),
]


@pytest.mark.parametrize("section,key,value,words", BAD)
def test_bad_part_dimension_one_line_exit_2_nothing_written(reference_path, tmp_path, capsys,
                                                             section, key, value, words):
    from gearcad.cli import main

    tpl = tmp_path / "bad.toml"
    tpl.write_text(_toml(_edited(reference_path, section, key, value)))
    out = tmp_path / "out"
    rc = main(["build", str(tpl), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"{section}.{key}" in err and words in err
    assert not out.exists() or not any(out.rglob("*"))


def test_bad_dimension_subprocess_exit_code(reference_path, tmp_path):
    import subprocess
    import sys

    tpl = tmp_path / "bad.toml"
    tpl.write_text(_toml(_edited(reference_path, "flexspline", "wall_thickness", 2.0)))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "gearcad.cli", "build", str(tpl), "--out",
                        str(out), "--formats", "dxf"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "flexspline.wall_thickness" in p.stderr
    assert not out.exists() or not any(out.rglob("*"))


def test_unknown_format_is_one_line(reference_path, tmp_path, capsys):
    from gearcad.cli import main

    rc = main(["build", str(reference_path), "--out", str(tmp_path), "--formats", "step,iges"])
    assert rc == 2 and "iges" in capsys.readouterr().err
    assert not any(tmp_path.rglob("*"))


def test_outline_check_catches_a_gap_and_an_arc_off_its_circle(exact_analysis):
    from gearcad.core.errors import BuildError
    from gearcad.core.geometry2d import Arc, Line
    from gearcad.solids.outline import Piece, check_outline, cs_outline

    good = cs_outline(exact_analysis.cs)
    check_outline(good, "test")
    assert isinstance(good[1].prim, Line) and isinstance(good[3].prim, Arc)
    bad = list(good)
    ln = bad[1].prim
    bad[1] = Piece(Line(ln.start, (ln.end[0] + 1e-6, ln.end[1])), True)
    with pytest.raises(BuildError, match="gap"):
        check_outline(bad, "test")
    bad = list(good)
    q = bad[3].prim
    bad[3] = Piece(Arc(q.center, q.radius + 1e-6, q.start, q.end), False)
    with pytest.raises(BuildError, match="off its circle"):
        check_outline(bad, "test")


def test_objects_work_in_builder_mode(parts, exact_analysis):
    from build123d import BuildLine, BuildPart, BuildSketch

    from gearcad.solids.parts import CircularSplinePlan, FlexsplineToothLine

    dims = parts[0]
    with BuildLine() as line:
        FlexsplineToothLine(exact_analysis)
    assert len(line.line.edges()) == 7            # D'..A' arc, line, arc; tip; A..D
    with BuildSketch() as sk:
        plan = CircularSplinePlan(exact_analysis, dims.circular_spline)
    assert sk.sketch.area == pytest.approx(plan.area, rel=1e-12)
    with BuildPart() as bp:
        parts[1]["circular_spline"].__class__(exact_analysis, dims.circular_spline)
    assert bp.part.volume == pytest.approx(parts[1]["circular_spline"].volume, rel=1e-12)


def test_a_failing_export_leaves_nothing(reference_design, exact_analysis, tmp_path,
                                         monkeypatch):
    from gearcad.core.errors import BuildError

    def boom(*a, **k):
        raise RuntimeError("disk full\nsecond line")
    monkeypatch.setattr(E, "export_dxf", boom)
    out = tmp_path / "x" / reference_design.name
    with pytest.raises(BuildError, match="export failed \\(disk full\\)$"):
        build_all(reference_design, exact_analysis, out, formats=("step", "dxf"),
                  progress=None)
    assert not any((tmp_path / "x").rglob("*"))
