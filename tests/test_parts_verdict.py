"""The verdict over the whole face width: the mesh check of the built parts as a stage of the
check, STEP files given in place of the built parts, and its pictures in the report."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

pytest.importorskip("build123d")

from gearcad.checks.pipeline import check_all  # noqa: E402
from gearcad.cli import main  # noqa: E402

#: the same WG angles in the 2D sweep and the mesh check: the same tooth positions
ANGLES = 37


@pytest.fixture(scope="module")
def reference_report(reference_design, exact_analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("parts") / reference_design.name
    return check_all(reference_design, out, angles=ANGLES, angles_3d=ANGLES, progress=None,
                     analysis=exact_analysis, backlash_teeth=2)


def test_reference_interferes_at_the_front_as_the_coning_stage_says(reference_report):
    from gearcad.checks.pipeline import exit_status

    s = reference_report["summary"]
    assert s["verdict"] == "interferes" and exit_status(reference_report) == 3
    rows = {r["section"]: r for r in s["face_width"]}
    assert list(rows) == ["front", "middle", "rear"]
    front = rows["front"]
    # the mesh check of the built parts, in the front section, within 0.5 um of the 2D stage
    assert front["clearance_mesh"] < -10e-3
    assert abs(front["clearance_mesh"] - front["clearance_2d"]) < 0.5e-3
    coning = {c["section"]: c for c in reference_report["coning"]}
    assert front["clearance_2d"] == pytest.approx(coning["front"]["min_clearance"])
    # the sentence says where: section, tooth, flank, WG angle, depth
    text = s["verdict_text"]
    assert "whole face width" in text and "front section" in text
    assert f"tooth {s['worst']['tooth']}" in text and "flank" in text and "WG angle" in text
    assert f"{-s['min_clearance'] * 1e3:.3f} um deep" in text
    assert s["band"] is not None and 0 < s["band"] <= 1e-4
    assert s["parts_check"].startswith("agrees")


def test_report_shows_the_sections_and_the_animation(reference_report):
    from PIL import Image

    d = Path(reference_report["paths"]["dir"])
    assert (d / "sections.png").is_file()
    gif = Image.open(d / "mesh_animation.gif")
    assert gif.n_frames >= 20
    html = (d / "report.html").read_text(encoding="utf-8")
    assert "<figure id='sections'><img alt='sections.png' src='data:image/png;base64," in html
    assert ("<figure id='animation'><img alt='mesh_animation.gif' "
            "src='data:image/gif;base64,") in html
    assert "The face width: smallest clearance per section" in html
    # the assembly as it runs, beside the page and linked from it
    glb = d / "assembly.glb"
    assert glb.is_file() and glb.read_bytes()[:4] == b"glTF"
    assert "<a href='assembly.glb'>assembly.glb</a>" in html
    assert reference_report["assembly"]["keyframes"] == 163
    assert reference_report["paths"]["assembly"] == str(glb)


def _nominal_template(reference_path, tmp: Path) -> Path:
    tpl = tmp / "nominal.toml"
    tpl.write_text(reference_path.read_text(encoding="utf-8").replace(
        "[check]", "[check]\nconing = false", 1), encoding="utf-8")
    return tpl


def _check(tpl, out, *extra):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["check", str(tpl), "--out", str(out), "--angles", str(ANGLES),
                   "--backlash-teeth", "2", *extra])
    rep = json.loads(next(Path(out).glob("*/check/report.json")).read_text())
    return rc, buf.getvalue().strip().splitlines()[-1], rep


@pytest.fixture(scope="module")
def nominal(reference_path, tmp_path_factory):
    d = tmp_path_factory.mktemp("nominal")
    return _check(_nominal_template(reference_path, d), d / "out")


def test_coning_off_meshes_in_the_nominal_section_only(nominal):
    rc, last, rep = nominal
    assert rc == 0, last
    assert last.startswith("VERDICT: meshes.") and "nominal section only" in last
    assert rep["parts_check"]["sections"] == ["middle"] and rep["parts_check"]["coning"] is False
    assert rep["summary"]["face_width_in_verdict"] is False


@pytest.fixture(scope="module")
def step_files(exact_analysis, tmp_path_factory):
    """The circular spline as built and the same turned 8e-5 rad about its axis, as STEP."""
    from build123d import Axis, export_step

    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    d = tmp_path_factory.mktemp("steps")
    parts = build_parts(exact_analysis, part_dims(exact_analysis.design, exact_analysis),
                        names=("flexspline", "circular_spline"))
    cs = parts["circular_spline"]
    turned = cs.rotate(Axis.Z, math.degrees(8e-5))
    export_step(turned, d / "cs_turned.step")
    export_step(parts["flexspline"], d / "fs.step")
    return d


def test_a_turned_circular_spline_changes_the_closing_flank(step_files, nominal, tmp_path,
                                                          reference_path):
    rc, last, rep = _check(_nominal_template(reference_path, tmp_path), tmp_path / "out",
                           "--cs-step", str(step_files / "cs_turned.step"))
    rep0 = nominal[2]
    pc, pc0 = rep["parts_check"], rep0["parts_check"]
    assert pc["sources"]["circular_spline"].endswith("cs_turned.step")
    assert pc["sources"]["flexspline"] == "built"
    change = [abs(a - b) for a, b in
              ((pc["min_clearance_right"][0], pc0["min_clearance_right"][0]),
               (pc["min_clearance_left"][0], pc0["min_clearance_left"][0]))]
    assert max(change) > 1e-3          # the flank the turn closes, by more than 1 um
    # the 2D engine never sees the file: its figures are the design's
    row, row0 = rep["summary"]["face_width"][0], rep0["summary"]["face_width"][0]
    assert row["clearance_2d"] == row0["clearance_2d"]
    assert row["disagrees"] and rep["summary"]["parts_check"].startswith("differs")


def test_a_wrong_step_is_refused_in_one_line(step_files, tmp_path, reference_path, capsys):
    # the flexspline given as the circular spline: valid, on the axis, not this part
    rc = main(["check", str(reference_path), "--out", str(tmp_path), "--angles", "9",
               "--no-coning", "--cs-step", str(step_files / "fs.step")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("gearcad: error: fs.step")
    rc = main(["check", str(reference_path), "--out", str(tmp_path), "--angles", "9",
               "--fs-step", str(tmp_path / "missing.step")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "no such file" in err[0]
    assert not list(tmp_path.glob("*/check"))          # nothing written


def test_api_takes_step_files(exact_analysis, step_files):
    import gearcad
    from gearcad.core.errors import DesignError

    with pytest.raises(DesignError, match="fs.step"):
        gearcad.check(exact_analysis, angles=9, coning=False,
                      cs_step=step_files / "fs.step")
    with pytest.raises(DesignError, match="mesh check"):
        gearcad.check(exact_analysis, angles=9, run_3d=False, fs_step=step_files / "fs.step")
