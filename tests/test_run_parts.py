"""The main job's mesh check takes the parts the job exports (built once, handed over by the
solids worker), or the STEP files given with ``--fs-step`` / ``--cs-step``."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest

pytest.importorskip("build123d")

from gearcad.cli import main  # noqa: E402

ANGLES = 37


def _nominal_template(reference_path, tmp: Path) -> Path:
    tpl = tmp / "nominal.toml"
    tpl.write_text(reference_path.read_text(encoding="utf-8").replace(
        "[check]", "[check]\nconing = false", 1), encoding="utf-8")
    return tpl


@pytest.fixture(scope="module")
def step_files(exact_analysis, tmp_path_factory):
    """The circular spline as the job exports it, turned 8e-5 rad about its axis, and the
    flexspline, as STEP files."""
    from build123d import Axis, export_step

    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    d = tmp_path_factory.mktemp("steps")
    parts = build_parts(exact_analysis, part_dims(exact_analysis.design, exact_analysis),
                        names=("flexspline", "circular_spline"))
    export_step(parts["circular_spline"].rotate(Axis.Z, math.degrees(8e-5)),
                d / "cs_turned.step")
    export_step(parts["flexspline"], d / "fs.step")
    return d


def _run(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["run", *map(str, argv)])
    return rc, out.getvalue().splitlines(), err.getvalue().strip().splitlines()


def test_run_judges_the_given_circular_spline_and_takes_the_exported_flexspline(
        step_files, reference_path, tmp_path):
    tpl = _nominal_template(reference_path, tmp_path)
    root = tmp_path / "out"
    rc, lines, err = _run(tpl, "--out", root, "--angles", ANGLES, "--formats", "dxf",
                          "--skip-load", "--cs-step", step_files / "cs_turned.step")
    assert rc in (0, 3), err
    folder = root / "hd20-i80-published"
    rep = json.loads((folder / "check" / "report.json").read_text())
    pc = rep["parts_check"]
    assert pc["sources"]["circular_spline"].endswith("cs_turned.step")
    assert pc["sources"]["flexspline"] == "built"
    # the flexspline the mesh check takes is the one the job built for its export
    assert any("took the flexspline as exported" in ln for ln in lines)
    assert not any("built the flexspline" in ln for ln in lines)
    # the design's own CS agrees with the 2D engine within the band; the turned one closes a
    # flank by far more than the band, so the mesh check's clearance moves off the 2D one
    row = rep["summary"]["face_width"][0]
    assert abs(row["clearance_mesh"] - row["clearance_2d"]) > 1e-3
    assert row["disagrees"] and rep["summary"]["parts_check"].startswith("differs")
    res = json.loads((folder / "result.json").read_text())
    assert res["check"]["summary"]["parts_check"] == rep["summary"]["parts_check"]
    # nothing left beside the design's folder (the handed-over parts are removed)
    assert sorted(p.name for p in root.iterdir() if not p.name.startswith(".")) \
        == ["hd20-i80-published"]


def test_run_refuses_a_wrong_step_file_in_one_line(step_files, reference_path, tmp_path):
    tpl = _nominal_template(reference_path, tmp_path)
    root = tmp_path / "out"
    # the flexspline given as the circular spline: valid, on the axis, not this part
    rc, _, err = _run(tpl, "--out", root, "--angles", 9, "--formats", "dxf", "--skip-load",
                      "--cs-step", step_files / "fs.step")
    assert rc == 2 and len(err) == 1 and err[0].startswith("gearcad: error: fs.step"), err
    assert "Traceback" not in "\n".join(err)
    assert not (root / "hd20-i80-published").exists()      # the output root as it was
    rc, _, err = _run(tpl, "--out", root, "--fs-step", tmp_path / "missing.step")
    assert rc == 2 and len(err) == 1 and "--fs-step" in err[0] and "no such file" in err[0]
    rc, _, err = _run(tpl, "--out", root, "--no-3d", "--cs-step", step_files / "fs.step")
    assert rc == 2 and len(err) == 1 and "--cs-step" in err[0] and "--no-3d" in err[0]


def test_api_run_refuses_step_files_without_the_mesh_check(reference_design, step_files,
                                                          tmp_path):
    import gearcad
    from gearcad.core.errors import DesignError

    with pytest.raises(DesignError, match="fs_step/cs_step"):
        gearcad.run(reference_design, tmp_path / "x", run_3d=False, progress=None,
                    cs_step=step_files / "cs_turned.step")
    assert not (tmp_path / "x").exists()


def test_the_mesh_check_job_takes_its_analysis_once():
    """The job reads one analysis; a second send (the main job and the check stages both
    hand it over) must not reach the pipe: where the analysis is larger than the pipe holds,
    the caller would wait to send it while the job waits to send its result (a member of a
    synthesised family hung so)."""
    from gearcad.checks.parts_job import PartsJob

    class Pipe:
        def __init__(self):
            self.sent = []

        def send(self, obj):
            self.sent.append(obj)

    pipe = Pipe()
    job = PartsJob(process=None, conn=pipe)
    job.send_analysis("analysis")
    job.send_analysis("analysis again")
    assert pipe.sent == ["analysis"]


def test_the_handed_over_meshes_give_the_check_of_the_solids(exact_analysis, tmp_path):
    """The solids worker hands the mesh check the tessellated tooth faces (arrays, so that the
    check's process needs no CAD kernel): read back, they are the meshes of the solids, and
    the check of them equals the check of the solids to the bit."""
    import numpy as np

    from gearcad.checks.parts_check import check_parts, part_bands, part_mesh
    from gearcad.checks.parts_job import _handed_over, needs_kernel, prepare_for_check
    from gearcad.checks.settings import resolve_settings
    from gearcad.solids.build import Handover, hand_over
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    a = exact_analysis
    settings = resolve_settings(a.design, "exact", True, 1001, None)
    parts = build_parts(a, part_dims(a.design, a), names=("flexspline", "circular_spline"))
    handover = Handover(tmp_path, prepare_for_check(settings))
    hand_over(handover, parts, a)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["circular_spline.npz",
                                                          "flexspline.npz"]
    got = _handed_over(handover, ("flexspline", "circular_spline"), lambda *_: None)
    bands = part_bands(a)
    for role, part in parts.items():
        if role not in got:
            continue
        want = part_mesh(a.design, role, part, bands[role], settings.tessellation)
        assert np.array_equal(got[role].nodes, want.nodes)
        assert np.array_equal(got[role].triangles, want.triangles)
        assert got[role].z_range == want.z_range and got[role].deflection == want.deflection
    kw = dict(levels=(0.0, 1.0), angles=5)
    meshed = check_parts(a, got["flexspline"], got["circular_spline"], **kw)
    solid = check_parts(a, parts["flexspline"], parts["circular_spline"], **kw)
    assert np.array_equal(meshed.right, solid.right)
    assert np.array_equal(meshed.left, solid.left)
    assert meshed.band == solid.band
    # only a STEP file to read, or a B-rep handed over, needs the CAD kernel
    assert not needs_kernel(None, None, None, handover)
    assert needs_kernel(None, None, None, tmp_path)
    assert needs_kernel(None, "fs.step", None, handover)
