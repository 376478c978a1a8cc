"""Synthesis per member of a family (``[family] synthesize = true``): each member's tooth is
searched and re-checked before its main job, the family folder's member template is the
synthesised one, the manifest records what the search found, and a re-run reuses it. The
member is light (a small budget, no solids, no mesh check)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gearcad.checks import synthesis as syn
from gearcad.family.members import load_family
from gearcad.files.templates import load_design, read_toml

LIGHT = ["--skip-build", "--no-3d", "--skip-load"]
SYNTHESIS = ('[synthesis]\nobjective = "load-sharing"\nmargin = 1.5\nbudget_evals = 8\n'
             'seed = 1\nno_3d = true\n')


def _family(tmp_path: Path, reference_path: Path, extra: str = SYNTHESIS,
            synthesize: str = "true") -> Path:
    p = tmp_path / "fam.toml"
    p.write_text(f'[family]\nname = "syn"\nbase = "{reference_path.as_posix()}"\n'
                 f'synthesize = {synthesize}\n[sweep]\nname = "hd{{size}}-i{{ratio}}"\n'
                 f'size = 20\nratio = 100\n{extra}')
    return p


def _run(fam: Path, out: Path, *extra):
    return subprocess.run([sys.executable, "-m", "gearcad", "family", str(fam), "--out",
                           str(out), "--jobs", "1", *LIGHT, *extra], capture_output=True,
                          text=True, timeout=600)


@pytest.fixture(scope="module")
def synthesised(tmp_path_factory, reference_path):
    tmp = tmp_path_factory.mktemp("family-synthesis")
    fam = _family(tmp, reference_path)
    r = _run(fam, tmp / "out")
    return fam, tmp / "out" / "syn", r


def test_each_member_is_synthesised_and_its_template_is_the_synthesised_one(synthesised):
    fam, root, r = synthesised
    assert r.returncode == 0, r.stdout + r.stderr
    name = "hd20-i100"
    made = root / name / "synthesis"
    summary = json.loads((made / "synthesis.json").read_text())
    assert summary["evaluations"] == 8 and summary["budget_ran_out"]
    # the family folder's template is the synthesised one, and it is what the member ran
    assert (root / f"{name}.toml").read_text() == (made / f"{name}.toml").read_text()
    d = load_design(root / f"{name}.toml")
    assert abs(d.g1_report["tangency_residual"]) < 1e-9
    assert d.parts["modification"]["backlash_allowance"] == pytest.approx(1.5)
    assert d.parts["modification"]["axial"] == "auto"
    raw = read_toml(root / f"{name}.toml")
    for k in syn.PARAMETERS:
        got = raw["wave_generator"][k] if k == "kappa" else raw["tooth"][k]
        assert got == summary["parameters"][k], k
    # the scaled base tooth is not what was written: the search moved it
    member = load_family(fam).members[0]
    assert any(abs(member.raw["tooth"][k] - summary["parameters"][k]) > 1e-6
               for k in ("rho_a", "rho_f", "la", "Xa"))
    # the member's own check agrees with the synthesis' re-check
    result = json.loads((root / name / "result.json").read_text())
    summ = result["check"]["summary"]
    assert summ["verdict"] == summary["verdict"] == "meshes"
    assert summ["min_clearance"] * 1e3 == pytest.approx(summary["min_clearance_um"], abs=1e-6)
    assert summ["min_clearance"] >= 1.5e-3 - summ["penetration_tolerance"]


def test_the_manifest_records_the_synthesis(synthesised):
    fam, root, r = synthesised
    row = next(csv.DictReader(open(root / "manifest.csv")))
    summary = json.loads((root / "hd20-i100" / "synthesis" / "synthesis.json").read_text())
    assert row["synthesis_objective"] == "load-sharing"
    assert float(row["synthesis_objective_value"]) == pytest.approx(summary["objective"],
                                                                     rel=1e-9)
    assert int(row["synthesis_evaluations"]) == 8
    assert float(row["tooth_rho_a_mm"]) == pytest.approx(summary["parameters"]["rho_a"])
    assert float(row["tooth_delta_L_deg"]) == pytest.approx(summary["parameters"]["delta_L_deg"])
    d = load_design(root / "hd20-i100.toml")
    assert float(row["w0_mm"]) == pytest.approx(d.w0, abs=1e-6)
    js = json.loads((root / "manifest.json").read_text())["members"][0]
    assert js["synthesis"]["parameters"] == summary["parameters"]
    assert js["synthesis"]["modification"]["backlash_allowance"] == pytest.approx(1.5)


def test_a_rerun_reuses_the_synthesised_member(synthesised, tmp_path):
    fam, root, _ = synthesised
    before = (root / "hd20-i100.toml").read_text()
    r = _run(fam, root.parent)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 to run, 1 reused" in r.stdout
    assert (root / "hd20-i100.toml").read_text() == before


@pytest.mark.parametrize("extra, synthesize, words", [
    ("[synthesis]\nspeed = 1\n", "true", "synthesis.speed: unknown key"),
    ('[synthesis]\nobjective = "cost"\n', "true", "synthesis.objective = 'cost': unknown"),
    ("[synthesis]\nbudget_evals = 0\n", "true", "synthesis.budget_evals = 0: must be"),
    ("[synthesis]\nmargin = -1.0\n", "true", "synthesis.margin = -1.0: must be"),
    ("", '"yes"', "family.synthesize = 'yes': must be true or false"),
])
def test_bad_synthesis_settings_are_one_line_errors(tmp_path, reference_path, extra,
                                                     synthesize, words):
    fam = _family(tmp_path, reference_path, extra, synthesize)
    r = _run(fam, tmp_path / "out")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
    assert not (tmp_path / "out" / "syn").exists()
