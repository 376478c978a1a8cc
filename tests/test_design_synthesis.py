"""Tooth synthesis (gearcad design): small budgets, every result re-checked from its file."""

from __future__ import annotations

import copy
import math

import pytest

import gearcad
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
    return gearcad.check(gearcad.analyze(d), **gearcad.api.SYNTHESIS_CHECK)


def test_synthesis_from_an_interfering_start_ends_meshing(tmp_path):
    # the reference tooth scaled to ratio 100 as the family scales it (given offsets), with a
    # tolerance of 0.03 um: it interferes (about 0.06 um)
    base = read_toml(REFERENCE)
    base["check"] = {"allowed_penetration": 0.03}
    req = syn.make_request(base, 20, 100)
    start = copy.deepcopy(req.template)
    start["tooth"]["derive_offsets"] = False
    assert not gearcad.check(gearcad.analyze(design_from_dict(start)),
                             **gearcad.api.SYNTHESIS_CHECK).meshes
    r = gearcad.design(size=20, ratio=100, base=base, budget_evals=6, seed=3,
                       out=tmp_path / "hd20-i100.toml")
    assert r.meshes and r.claimed == "meshes" and r.slacks["mesh"] >= 0
    assert _rechecked(r.path).meshes
    assert r.history_path.read_text().count("\n") == r.evaluations + 1
    assert r.plot_path.stat().st_size > 0


def test_the_same_seed_gives_the_same_template_whatever_the_jobs(tmp_path):
    a = gearcad.design(size=20, ratio=100, budget_evals=10, seed=7, jobs=1)
    b = gearcad.design(size=20, ratio=100, budget_evals=10, seed=7, jobs=2)
    assert a.template == b.template and a.objective == b.objective


def test_a_tiny_budget_still_writes_a_checked_template_and_says_so(tmp_path, capsys):
    out = tmp_path / "t.toml"
    code = main(["design", "--size", "20", "--ratio", "100", "--budget-evals", "3",
                 "--jobs", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "the evaluation budget (3) ran out" in text and "best design so far" in text
    assert "slack mesh" in text and "term load-sharing" in text
    assert _rechecked(out).meshes
    assert (tmp_path / "design.csv").is_file() and (tmp_path / "design.png").is_file()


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
    r = gearcad.design(size=20, ratio=60, lobes=3, budget_evals=5, seed=1,
                       out=tmp_path / "n3.toml")
    d = load_design(r.path)
    assert d.lobes == 3 and d.z1 == 180 and d.z2 == 183
    assert r.meshes and _rechecked(r.path).meshes
    assert math.isfinite(r.objective)
