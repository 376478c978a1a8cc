"""Gear families: expansion, scaling with the module, named errors, the parallel batch."""

import csv
import json
import subprocess
import sys

import pytest

from gearcad.core.errors import DesignError
from gearcad.family.members import expand_member, load_family


def test_members_scale_with_the_module(reference_path):
    fam = load_family(reference_path.parent / "hd-i80-family.toml")
    by = {m.name: m.design for m in fam.members}
    ref, big = by["hd20-i80"], by["hd25-i80"]
    f = big.module / ref.module
    assert big.tooth.rho_a == pytest.approx(ref.tooth.rho_a * f)
    assert big.tooth.la == pytest.approx(ref.tooth.la * f)
    assert big.tooth.delta_L == ref.tooth.delta_L            # angles do not scale
    assert big.w0 == pytest.approx(ref.w0 * f)               # kappa * m * (z2 - z1) / 2
    assert by["hd20-i50"].ratio == pytest.approx(50.0)


def test_member_overrides_win():
    base = {"name": "b", "gear": {"module": 1.0}, "tooth": {"ha": 0.6, "h": 1.5}}
    raw = expand_member(base, {"name": "m", "gear": {"module": 2.0}, "tooth": {"ha": 1.0}},
                        True)
    assert raw["tooth"] == {"ha": 1.0, "h": 3.0}
    assert raw["name"] == "m" and base["tooth"]["h"] == 1.5   # base untouched


def test_bad_member_is_named_and_kept(tmp_path, reference_path):
    fam = tmp_path / "f.toml"
    fam.write_text(f'[family]\nname = "f"\nbase = "{reference_path}"\n'
                   '[[member]]\nname = "ok"\n[[member]]\nname = "bad"\ntooth = { Xa = 0.9 }\n')
    ok, bad = load_family(fam).members
    assert ok.design is not None and not ok.error
    assert bad.design is None and bad.error.startswith("member 'bad': tooth.Xa")


def test_broken_family_file_is_refused(tmp_path, reference_path):
    fam = tmp_path / "f.toml"
    fam.write_text(f'[family]\nname = "f"\nbase = "{reference_path}"\nspeed = 3\n')
    with pytest.raises(DesignError, match="family.speed: unknown key"):
        load_family(fam)


def test_family_batch_in_parallel(tmp_path, reference_path):
    fam = tmp_path / "f.toml"
    fam.write_text(f'[family]\nname = "fam"\nbase = "{reference_path}"\n'
                   '[[member]]\nname = "a"\n'
                   '[[member]]\nname = "b"\ngear = {{ module = 0.25 }}\n'
                   '[[member]]\nname = "tight"\ncircular_spline = {{ max_arc_gap = 1e-4 }}\n'
                   .replace("{{", "{").replace("}}", "}"))
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "family", str(fam), "--out",
                        str(tmp_path / "out"), "--jobs", "2", "--skip-build", "--skip-check",
                        "--samples", "201"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr   # one member fails, cleanly
    root = tmp_path / "out" / "fam"
    rows = {row["name"]: row for row in csv.DictReader(open(root / "manifest.csv"))}
    assert rows["a"]["status"] in ("OK", "WARNINGS") and rows["b"]["status"] in ("OK", "WARNINGS")
    assert rows["tight"]["status"] == "SOLVE_FAILED"
    assert "max_arc_gap" in rows["tight"]["message"]
    # the smaller module gives proportionally smaller CS arcs
    assert float(rows["b"]["concave_radius_mm"]) == pytest.approx(
        float(rows["a"]["concave_radius_mm"]) * 0.25 / 0.3175, rel=2e-3)
    member = json.loads((root / "a" / "analysis.json").read_text())
    assert member["name"] == "a"
    assert (root / "a.toml").read_text().count("[tooth]") == 1   # re-runnable member template
    assert (root / "family.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("flags, msg", [
    (["--scheduler", "somewhere"], "--scheduler 'somewhere': use tcp://HOST:PORT or local:N"),
    (["--scheduler", "local:0"], "--scheduler local:0: local:N needs N >= 1 workers"),
])
def test_bad_flags_are_named(tmp_path, reference_path, flags, msg):
    fam = reference_path.parent / "hd-i80-family.toml"
    r = subprocess.run([sys.executable, "-m", "gearcad", "family", str(fam), "--out",
                        str(tmp_path), *flags], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip() == f"gearcad: error: {msg}", r.stderr
    assert not any(tmp_path.iterdir())        # nothing written
