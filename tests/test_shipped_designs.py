"""The synthesised designs shipped in ``templates/designs/`` (written by ``gearcad design``
through ``benchmarks/design_cases.py`` and by ``gearcad family --synthesize``): each is a
valid, exactly G1 template whose objective and nominal-section clearance read as the README
prints them, recomputed here from the template alone; one of them is checked over the whole
face width."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import gearcad
from gearcad.checks import synthesis as syn
from gearcad.files.templates import load_design, read_toml

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ROOT / "templates" / "designs"
README = ROOT / "README.md"


def readme_block(marker: str) -> dict[str, list[str]]:
    """``{design: [cells after the first]}`` of the README table between the markers."""
    text = README.read_text(encoding="utf-8")
    block = text.split(f"<!-- {marker}:start -->")[1].split(f"<!-- {marker}:end -->")[0]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) > 2 and cells[0] not in ("design", "member") \
                and not set(cells[0]) <= set("-: "):
            rows[cells[0]] = cells[1:]
    return rows


def shipped(marker: str):
    return [(name, cells) for name, cells in readme_block(marker).items()]


def _path(name: str) -> Path:
    """A case (``hd20-i100``: ``templates/designs/hd20-i100.toml``) or a family member
    (``hd-size20-ratios/hd20-i50``: the member in the family's folder)."""
    path = DESIGNS / f"{name}.toml"
    assert path.is_file(), path
    return path


def _request_of(raw: dict):
    """The synthesis request the template was written for: its own gear and modification."""
    size, ratio, lobes = syn.base_size_ratio(raw)
    margin = float(raw["modification"].get("backlash_allowance", 0.0)) * 1e-3
    return syn.make_request(raw, size, ratio, lobes, margin=margin, name=raw["name"])


def _vector(req, raw: dict):
    m = req.module
    t, wg = raw["tooth"], raw["wave_generator"]
    return [wg[k] if k == "kappa" else (t[k] / m if k in syn.LENGTHS else t[k])
            for k in syn.PARAMETERS]


ROWS = shipped("golden-synthesis") + shipped("golden-family-synthesis")


@pytest.mark.parametrize("name, cells", ROWS, ids=[r[0] for r in ROWS])
def test_a_shipped_design_reads_as_the_readme_prints_it(name, cells):
    path = _path(name)
    raw = read_toml(path)
    d = load_design(path)
    assert d.name == name.split("/")[-1]
    assert abs(d.g1_report["tangency_residual"]) < 1e-9
    gear, objective, clearance = cells[:3]
    assert gear == f"{d.z1} / {d.z2}, {d.module:.4f} mm"
    req = _request_of(raw)
    row = syn.evaluate(req, _vector(req, raw))
    # the template's own values are the search's (rounded to the nanometre): the same row
    assert syn.template_of(req, _vector(req, raw))["tooth"] == raw["tooth"]
    assert row["feasible"], row
    assert objective == f"{row['objective']:.4f}"
    # the nominal section as the check sweeps it (181 WG angles, the modified tooth), and its
    # verdict against the check's tolerance
    from gearcad.checks.axial import nominal_section_engine
    from gearcad.checks.clearance import sweep
    from gearcad.checks.pipeline import penetration_tolerance

    a = gearcad.analyze(d)
    nominal = float(sweep(nominal_section_engine(d, a.profile, a.cs), 181).both.min())
    assert clearance == f"{nominal * 1e3:+.3f} µm"
    assert nominal >= -penetration_tolerance(a, None)[0]
    assert d.parts["modification"]["axial"] == "auto"
    assert math.isfinite(row["peak_pressure"])


def test_the_face_width_of_a_shipped_design_meshes():
    # the middle case, over the whole face width by the 2D engine (the automatic axial law
    # solved for it); the benchmark re-checks every case with the mesh check of the parts
    d = load_design(_path("hd20-i100"))
    r = gearcad.check(gearcad.analyze(d), run_3d=False)
    assert r.meshes
    rows = r.report["summary"]["face_width"]
    assert len(rows) >= 3
    said = f"hd20-i100's smallest clearance over its\nthree sections by the 2D engine is " \
        f"{r.min_clearance * 1e3:+.3f} µm."
    assert said in README.read_text(encoding="utf-8")


def test_the_scaled_published_tooth_scores_as_the_readme_says():
    # the start of the search: the published tooth scaled to size 20, ratio 100
    req = syn.make_request(read_toml(ROOT / "templates" / "hd20-i80-reference.toml"), 20, 100,
                           margin=2e-3)
    start = syn.evaluate(req, syn.start_vector(req))
    assert "(the scaled published tooth: about " \
        f"{round(start['objective'], 1):.1f})" in " ".join(README.read_text().split())
