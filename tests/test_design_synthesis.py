"""Tooth synthesis (gearcad design): small budgets, every result re-checked from its file."""

from __future__ import annotations

import copy
import math

import pytest

import gearcad
from gearcad.api import SYNTHESIS_CHECK
from gearcad.checks import synthesis as syn
from gearcad.cli import main
from gearcad.core.design import design_from_dict
from gearcad.files.templates import load_design, read_toml

from pathlib import Path

REFERENCE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"


def _rechecked(path):
    d = load_design(path)
    assert abs(d.g1_report["tangency_residual"]) < 1e-9        # exactly G1
    assert abs(d.g1_report["bc_length_residual"]) < 1e-9
    # the nominal section, as the synthesis judges it (gearcad.api.SYNTHESIS_CHECK)
    return gearcad.check(gearcad.analyze(d), **SYNTHESIS_CHECK)


def test_synthesis_from_an_interfering_start_ends_meshing(tmp_path, capsys):
    # the published tooth scaled to ratio 100 as the family scales it, unmodified: under the
    # cup's coning it interferes at the ends of the face width (by about 10 um)
    start = copy.deepcopy(syn.make_request(read_toml(REFERENCE), 20, 100).template)
    start.pop("modification")
    start["tooth"]["derive_offsets"] = False
    before = gearcad.check(gearcad.analyze(design_from_dict(start)), run_3d=False)
    assert not before.meshes and before.min_clearance < -5e-3
    # seed 7 finds a candidate with the guard in hand within 6 evaluations
    r = gearcad.design(size=20, ratio=100, budget_evals=6, seed=7,
                       out=tmp_path / "hd20-i100.toml")
    assert r.meshes and r.claimed == "meshes" and r.slacks["mesh"] >= 0
    assert _rechecked(r.path).meshes
    # the full re-check judged the whole face width, with the mesh check of the built parts
    rows = r.check.report["summary"]["face_width"]
    assert len(rows) >= 3 and all(row["clearance_mesh"] is not None for row in rows)
    assert min(row["clearance"] for row in rows) >= -r.check.tolerance
    # the written template carries the automatic axial law for the cup's coning
    assert read_toml(r.path)["modification"]["axial"] == "auto"
    assert r.history_path.read_text().count("\n") == r.evaluations + 1
    assert r.plot_path.stat().st_size > 0
    # and gearcad check of the written file says so, with its exit status
    capsys.readouterr()
    assert main(["check", str(r.path), "--out", str(tmp_path / "out"), "--no-3d"]) == 0
    assert "VERDICT: meshes" in capsys.readouterr().out


def test_the_same_seed_gives_the_same_template_whatever_the_jobs(tmp_path):
    cheap = SYNTHESIS_CHECK         # the re-check is not what this is about
    a = gearcad.design(size=20, ratio=100, budget_evals=6, seed=7, jobs=1, recheck=cheap)
    b = gearcad.design(size=20, ratio=100, budget_evals=6, seed=7, jobs=2, recheck=cheap)
    assert a.template == b.template and a.objective == b.objective


def test_a_tiny_budget_still_writes_a_checked_template_and_says_so(tmp_path, capsys):
    out = tmp_path / "t.toml"
    code = main(["design", "--size", "20", "--ratio", "100", "--budget-evals", "3",
                 "--jobs", "1", "--no-3d", "--out", str(out)])
    text = capsys.readouterr().out
    # the scaled published tooth: it meets the margin in the nominal section but not with the
    # guard in hand, so the search cannot decide; the exit status follows the full check
    summary = __import__("json").loads((tmp_path / "synthesis.json").read_text())
    assert summary["claimed"] == syn.UNDECIDED and "could not decide" in text
    assert code == (0 if summary["meshes"] else 3)
    assert "the evaluation budget (3) ran out" in text and "best design so far" in text
    assert "slack mesh" in text and "term load-sharing" in text
    assert _rechecked(out).meshes
    assert (tmp_path / "design.csv").is_file() and (tmp_path / "design.png").is_file()
    assert "built parts were not checked" in text          # --no-3d says so


def test_a_margin_becomes_the_allowance_and_the_face_width_keeps_it(tmp_path, capsys):
    # --from alone: the template's own gear (size 20, ratio 80); the margin is the allowance
    out = tmp_path / "m.toml"
    code = main(["design", "--from", str(REFERENCE), "--margin", "1.5", "--budget-evals", "4",
                 "--jobs", "1", "--no-3d", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    d = load_design(out)
    assert d.z1 == 160 and d.z2 == 162 and d.module == pytest.approx(0.3175)
    written = read_toml(out)["modification"]
    assert written == {"axial": "auto", "backlash_allowance": 1.5}
    assert d.parts["modification"]["backlash_allowance"] == 1.5
    summary = __import__("json").loads((tmp_path / "synthesis.json").read_text())
    assert summary["margin_um"] == pytest.approx(1.5) and summary["verdict"] == "meshes"
    # every section of the face width keeps the margin, less the tolerance
    assert summary["min_clearance_um"] >= 1.5 - summary["tolerance_um"]
    assert "whole face width" in text


def test_size_without_ratio_is_a_one_line_error(tmp_path, capsys):
    code = main(["design", "--size", "20", "--out", str(tmp_path / "x.toml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--size and --ratio" in err


@pytest.mark.parametrize("argv, words", [
    (["--ratio", "5"], "below the least that 2 lobes allow"),
    (["--ratio", "100", "--margin", "5000"], "larger than the tooth"),
    (["--ratio", "100.3"], "must be a whole number"),
    (["--ratio", "100", "--objective", "speed"], "unknown"),
])
def test_impossible_requests_are_one_line_errors(tmp_path, capsys, argv, words):
    out = tmp_path / "x.toml"
    code = main(["design", "--size", "20", *argv, "--budget-evals", "2", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("gearcad: error: ") and words in err
    assert list(tmp_path.iterdir()) == []


def test_an_invalid_candidate_gets_a_penalty_not_an_exception():
    req = syn.make_request(read_toml(REFERENCE), 20, 100)
    x = syn.start_vector(req)
    x[syn.PARAMETERS.index("la")] = 1.6          # with a small rho_a: no tip left
    x[syn.PARAMETERS.index("rho_a")] = 1.4
    row = syn.evaluate(req, x)
    assert not row["valid"] and row["score"] == syn.INVALID and row["error"]


def test_a_three_lobe_synthesis_meshes(tmp_path):
    # seed 5 finds a candidate with the guard in hand within 8 evaluations (the scaled
    # published tooth interferes at three lobes); checked over the face width
    r = gearcad.design(size=20, ratio=60, lobes=3, budget_evals=8, seed=5,
                       out=tmp_path / "n3.toml", recheck={"run_3d": False})
    d = load_design(r.path)
    assert d.lobes == 3 and d.z1 == 180 and d.z2 == 183
    assert r.meshes and _rechecked(r.path).meshes
    assert math.isfinite(r.objective)
