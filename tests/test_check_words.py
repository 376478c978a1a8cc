"""What a user meets around the numbers: the settings a command takes from the template, the
tolerance the verdict applies and the words it says it in, the warnings the report carries,
strict JSON, one-line errors and help texts that agree with the code."""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gearcad.cli import main

ROOT = Path(__file__).resolve().parents[1]
GUIDE = (ROOT / "docs" / "guide.md").read_text(encoding="utf-8")


def _template(tmp_path, reference_path, name="words", **sections) -> Path:
    """The reference template with ``sections`` merged in, written to ``tmp_path``."""
    import tomli_w

    t = tomllib.loads(reference_path.read_text(encoding="utf-8"))
    t["name"] = name
    for sec, keys in sections.items():
        t.setdefault(sec, {}).update(keys)
    p = tmp_path / f"{name}.toml"
    p.write_bytes(tomli_w.dumps(t).encode())
    return p


@pytest.fixture(scope="module")
def hd20_i100():
    """hd20-i100 of templates/family-size20-ratios.toml (its tooth unmodified): the fitted CS
    arcs are bridged by a common tangent (a 0.69 um gap), the flank as built lies 0.069 um
    from the exact conjugate."""
    from gearcad.family.members import load_family

    import dataclasses

    fam = load_family(ROOT / "templates" / "family-size20-ratios.toml")
    d = next(m.design for m in fam.members if m.design.name == "hd20-i100")
    # the member without the reference template's tooth modification: the tooth as scaled
    return dataclasses.replace(d, parts={k: v for k, v in d.parts.items()
                                         if k != "modification"})


@pytest.fixture(scope="module")
def hd20_i100_analysis(hd20_i100):
    from gearcad.core.analysis import analyze

    return analyze(hd20_i100, "exact", "envelope", 1001)


def _evaluate(design, analysis=None, **given):
    from gearcad.checks import pipeline
    from gearcad.checks.settings import resolve_settings

    samples = 1001 if analysis is None else len(set(analysis.roots.s))
    s = resolve_settings(design, "exact", False, samples, False, **given)
    return pipeline.evaluate(design, s, analysis, progress=None)


# ---------------------------------------------------------------------------------------------
# the tolerance: the built flank's deviation from the exact conjugate


def test_flank_deviation_is_the_built_flank_against_a_dense_brute_force(hd20_i100_analysis):
    """The deviation of the flank as built (concave arc, bridge, convex arc) from the exact
    conjugate points, against the distance to the chain sampled every nanometre (a brute
    force: nearest sample, no closed form)."""
    from scipy.spatial import cKDTree

    cs = hd20_i100_analysis.cs
    assert cs.gap_kind == "common tangent" and cs.gap > 1e-4    # a real bridge
    pts = np.vstack([p.points(1.0, min_points=int(p.length / 1e-6) + 2)
                     for p in cs.flank_chain()])
    brute = float(cKDTree(pts).query(cs.exact_points)[0].max())
    assert hd20_i100_analysis.flank_deviation == cs.flank_deviation
    assert cs.flank_deviation == pytest.approx(brute, abs=1e-9)
    assert max(cs.concave.max_deviation, cs.convex.max_deviation) <= cs.flank_deviation + 1e-9
    assert cs.flank_deviation == pytest.approx(0.06935e-3, abs=1e-8)


def test_hd20_i100_meshes_within_its_flank_deviation(hd20_i100, hd20_i100_analysis):
    """0.061 um deep against the built flank's 0.069 um (plus the resolution): the tolerance is
    the flank as built."""
    from gearcad.checks.pipeline import RESOLUTION

    ctx, report = _evaluate(hd20_i100, hd20_i100_analysis, angles=181)
    s = report["summary"]
    assert s["penetration_tolerance"] == hd20_i100_analysis.cs.flank_deviation + RESOLUTION
    assert s["max_penetration"] == pytest.approx(0.0612e-3, abs=1e-7)
    assert s["verdict"] == "meshes" and s["design_verdict"] == "meshes"
    assert "0.070 um" in s["verdict_text"] and "flank as built" in s["verdict_text"]
    assert "flank as built" in s["penetration_tolerance_why"]


def test_allowed_penetration_key_sets_the_tolerance(hd20_i100, hd20_i100_analysis):
    """[check] allowed_penetration (um) replaces the default and the verdict says so; a
    negative value demands that clearance."""
    from gearcad.checks.settings import resolve_settings

    d = hd20_i100.replace(check={"allowed_penetration": 0.05})
    assert resolve_settings(d).allowed_penetration == pytest.approx(0.05e-3, abs=1e-15)
    _, rep = _evaluate(d, hd20_i100_analysis, angles=31)
    s = rep["summary"]
    assert s["verdict"] == "interferes" and s["penetration_tolerance"] == pytest.approx(5e-5)
    assert "allowed_penetration = 0.05 um" in s["verdict_text"]
    _, rep = _evaluate(hd20_i100.replace(check={"allowed_penetration": 2.0}),
                       hd20_i100_analysis, angles=31)
    assert rep["summary"]["verdict"] == "meshes"
    assert "allowed_penetration = 2 um" in rep["summary"]["verdict_text"]
    # a demanded clearance of 1 um: the set touches (min clearance <= 0), so it falls short
    _, rep = _evaluate(hd20_i100.replace(check={"allowed_penetration": -1.0}),
                       hd20_i100_analysis, angles=31)
    assert rep["summary"]["verdict"] == "interferes"
    assert "clearance of 1 um demanded" in rep["summary"]["verdict_text"]


@pytest.mark.parametrize("value, needle", [("0.5", "must be a number"),
                                           (1e4, "must lie in [-100.0, 100.0]"),
                                           (math.nan, "must be finite")])
def test_allowed_penetration_is_validated(reference_design, value, needle):
    from gearcad.core.errors import DesignError

    with pytest.raises(DesignError, match=re.escape("check.allowed_penetration")) as e:
        reference_design.replace(check={"allowed_penetration": value})
    assert needle in str(e.value)


def test_allowed_penetration_is_in_the_guide_key_table():
    row = next(ln for ln in GUIDE.splitlines() if ln.startswith("| `allowed_penetration` |"))
    assert "um" in row and "flank as built" in row


# ---------------------------------------------------------------------------------------------
# one vocabulary


def test_one_vocabulary_api_report_and_console(exact_analysis):
    """'meshes' / 'interferes' in the API, the report and the console alike."""
    import gearcad
    from gearcad.checks.pipeline import verdict_lines

    r = gearcad.check(exact_analysis, angles=31, coning=False)
    assert r.verdict == "meshes" and r.meshes and r.exit_status == 0
    assert r.report["summary"]["verdict"] == "meshes"
    assert r.report["summary"]["coning_verdict"] == "not run"
    assert verdict_lines(r.report)[-1].startswith("VERDICT: meshes. ")
    tight = gearcad.check(exact_analysis, angles=31, coning=False, allowed_penetration=0.01)
    assert tight.verdict == "interferes" and not tight.meshes and tight.exit_status == 3
    assert verdict_lines(tight.report)[-1].startswith("VERDICT: interferes. ")


# ---------------------------------------------------------------------------------------------
# warnings: one list, in report.json, result.json and on the page, the reason in the box


@pytest.fixture(scope="module")
def run_out(tmp_path_factory, reference_path):
    """``gearcad run`` of the reference with ``[check] angles = 31`` and no coning sections."""
    import contextlib
    import io

    tmp = tmp_path_factory.mktemp("run")
    t = _template(tmp, reference_path, check={"angles": 31, "coning": False})
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["run", str(t), "--out", str(tmp / "out"), "--skip-build", "--no-3d",
                   "--samples", "301"])
    return rc, buf.getvalue(), tmp / "out" / "words"


def test_run_takes_the_template_angles(run_out):
    rc, out, d = run_out
    assert rc == 0, out
    assert "x 31 WG angles" in out and not re.search(r"\b181 WG angles", out)
    rep = json.loads((d / "check" / "report.json").read_text())
    assert rep["settings"]["angles"] == 31 and len(rep["map"]["theta"]) == 31


def test_run_angles_flag_defers_to_the_template():
    from gearcad.cli import _parser

    args = _parser().parse_args(["run", "t.toml"])
    assert args.angles is None


def test_hertz_warnings_reach_report_json_result_json_and_the_page(run_out):
    rc, out, d = run_out
    rep = json.loads((d / "check" / "report.json").read_text())
    res = json.loads((d / "result.json").read_text())
    hertz = [w for w in rep["warnings"] if "Hertz" in w]
    assert hertz, rep["warnings"]
    assert rep["warnings"] == res["warnings"] == res["check"]["warnings"]
    assert all(f"  warning: {w}" in out.splitlines() for w in rep["warnings"])
    page = (d / "check" / "report.html").read_text(encoding="utf-8")
    box = re.search(r"<div class='verdict (\w+)' id='verdict'>(.*?)</div>", page, re.S)
    assert box.group(1) == "warn"                   # meshes, with a warning to heed
    assert "near-conforming contact" in box.group(2)
    # with [check] coning = false the box also says the nominal section was judged alone
    cautions = rep["summary"]["cautions"]
    assert cautions[0].startswith("the nominal section only")
    assert cautions[1:] == rep["warnings"]


def test_amber_box_always_says_why():
    from gearcad.checks import report as rep

    base = {"verdict": "meshes", "verdict_text": "The set meshes.", "rule": "r",
            "coning_verdict": "interferes", "coning_verdict_text": "coning sections interfere",
            "mesh_3d": "not run"}
    cls, _, _, why = rep.verdict_box(base)
    assert cls == "warn" and any("coning sections interfere" in w for w in why)
    cls, _, _, why = rep.verdict_box({**base, "coning_verdict": "meshes"})
    assert cls == "ok" and why == []
    cls, _, _, why = rep.verdict_box({**base, "coning_verdict": "meshes",
                                      "cautions": ["a warning"]})
    assert cls == "warn" and why == ["a warning"]


def test_contact_section_says_when_it_cannot_be_had(exact_analysis, monkeypatch):
    """No branch with a finite pressure: no contact table, and a warning says so; an
    unexpected error in the contact quantities is not swallowed."""
    from gearcad.checks import pipeline
    from gearcad.engineering import contact as contact_mod

    summary, warnings = pipeline.contact_section(exact_analysis)
    assert summary and all(math.isfinite(c["p0_max_MPa"]) for c in summary)

    class Empty:
        warnings = ()

        def summary(self):
            return []

    monkeypatch.setattr(contact_mod, "contact_quantities", lambda a: Empty())
    summary, warnings = pipeline.contact_section(exact_analysis)
    assert summary is None and any("contact pressure" in w for w in warnings)

    def broken(a):
        raise KeyError("face_width")

    monkeypatch.setattr(contact_mod, "contact_quantities", broken)
    with pytest.raises(KeyError):
        pipeline.contact_section(exact_analysis)


# ---------------------------------------------------------------------------------------------
# strict JSON


def test_write_json_is_strict(tmp_path):
    """Non-finite numbers become null (JSON has no NaN or Infinity), nested or numpy."""
    from gearcad.files.outputs import write_json

    p = write_json(tmp_path / "x.json", {
        "nan": float("nan"), "inf": [math.inf, 1.5, -math.inf], "np": np.float64("nan"),
        "arr": np.array([np.nan, 2.0]), "nested": {"t": (np.float32(np.inf), 3)},
        "ok": 0.1, "i": np.int64(4), "b": np.bool_(True)})

    def refuse(name):
        raise AssertionError(f"non-strict JSON constant {name}")

    data = json.loads(p.read_text(), parse_constant=refuse)
    assert data == {"nan": None, "inf": [None, 1.5, None], "np": None, "arr": [None, 2.0],
                    "nested": {"t": [None, 3]}, "ok": 0.1, "i": 4, "b": True}


def test_json_text_is_the_rewritten_records_text_whatever_the_values():
    """The JSON of a record encoded as it is equals the JSON of the record with every number
    rewritten by finite_json first (the text written where a value is not finite), over seeded
    nested records of Python and numpy values, finite or not."""
    from gearcad.files.outputs import finite_json, json_default, json_text

    rng = np.random.default_rng(5)
    specials = [math.nan, math.inf, -math.inf, -0.0, 1e-300, 2.5e17]

    def value(depth):
        k = rng.integers(0, 9 if depth < 3 else 6)
        x = float(rng.normal()) if rng.random() < 0.8 else specials[rng.integers(6)]
        return [lambda: x, lambda: np.float64(x), lambda: np.float32(x),
                lambda: int(rng.integers(-5, 5)), lambda: np.int64(rng.integers(9)),
                lambda: np.array(rng.normal(size=rng.integers(0, 4)).tolist()
                                 + ([x] if rng.random() < 0.5 else [])),
                lambda: [value(depth + 1) for _ in range(rng.integers(0, 4))],
                lambda: tuple(value(depth + 1) for _ in range(rng.integers(0, 3))),
                lambda: {f"k{i}": value(depth + 1) for i in range(rng.integers(0, 4))}][k]()

    finite = 0
    for _ in range(400):
        rec = {"a": value(0), "b": [value(1), {"c": value(1)}], "s": "text", "n": None}
        slow = json.dumps(finite_json(rec), indent=2, allow_nan=False, default=json_default)
        try:
            json.dumps(rec, allow_nan=False, default=json_default)
            finite += 1
        except ValueError:
            pass
        assert json_text(rec) == slow
    assert 50 < finite < 350       # both ways taken


# ---------------------------------------------------------------------------------------------
# design.json of a variant


def test_design_json_records_the_variant(reference_design, exact_analysis):
    pytest.importorskip("build123d")
    from gearcad.solids.build import design_record
    from gearcad.solids.dims import PART_NAMES

    variant = reference_design.replace(name="k11", kappa=1.1)

    class Dims:
        def as_dict(self):
            return {}

    rec = design_record(variant, exact_analysis, Dims(), {n: {} for n in PART_NAMES}, {}, [],
                        (1e-5, 1e-3, 0.1), {})
    t = rec["inputs"]["template"]
    assert t["name"] == "k11" and t["wave_generator"]["kappa"] == 1.1
    assert t == variant.to_dict()


# ---------------------------------------------------------------------------------------------
# one-line errors


def test_backlash_teeth_limit_is_the_table(reference_path, tmp_path, capsys):
    """The table holds teeth 0 .. z1/(2 lobes) = 40 from the major axis: 41 teeth at most."""
    assert main(["check", str(reference_path), "--backlash-teeth", "50", "--out",
                 str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("gearcad: error: --backlash-teeth = 50") and "[1, 41]" in err
    assert not any(tmp_path.iterdir())
    t = _template(tmp_path, reference_path, check={"backlash_teeth": 42})
    assert main(["check", str(t), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "check.backlash_teeth = 42" in err and "[1, 41]" in err


def test_backlash_table_reaches_the_limit(reference_design, engine):
    from gearcad.checks.pipeline import CheckContext, stage_backlash
    from gearcad.checks.settings import resolve_settings

    s = resolve_settings(reference_design, backlash_teeth=41)
    ctx = CheckContext(design=reference_design, analysis=None, settings=s, engine=engine,
                       kinematics=None, say=lambda *_: None)
    table = stage_backlash(ctx).table
    assert [r["tooth"] for r in table] == list(range(41))


def test_mm_key_limit_in_mm(reference_design):
    from gearcad.core.analysis import analyze
    from gearcad.core.errors import SolveError

    d = reference_design.replace(circular_spline={"max_arc_gap": 1e-4})
    with pytest.raises(SolveError) as e:
        analyze(d, "exact", "envelope", 301)
    msg = str(e.value)
    assert "limit circular_spline.max_arc_gap = 0.0001 mm" in msg and "1.058 um" in msg


def test_exact_spline_warning_names_the_key():
    """A three-lobe design whose fitted flank lies 2.4 um from the exact conjugate."""
    from gearcad.core.analysis import analyze
    from gearcad.core.design import design_from_dict
    from tests.designs import make_template

    a = analyze(design_from_dict(make_template(20, 50, 3, "cosine", 1.0, name="t3")))
    assert a.cs.flank_deviation > 1e-3
    w = [x for x in a.warnings if "from the exact conjugate" in x]
    assert w and "circular_spline.exact_spline = true" in w[0]


# ---------------------------------------------------------------------------------------------
# words that agree


def _help(command: str) -> str:
    import argparse

    from gearcad.cli import _parser

    p = _parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command].format_help()


@pytest.mark.parametrize("command", ["analyze", "build", "check", "run", "sensitivity",
                                     "render"])
def test_help_shows_no_empty_defaults(command):
    text = " ".join(_help(command).split())
    assert "(default: None)" not in text and "(default: False)" not in text


def test_run_help_names_every_exit_status():
    text = " ".join(_help("run").split())
    for status in ("0 ", "2 ", "3 ", "130 ", "143 "):
        assert status in text


def test_render_is_described_with_every_format_it_reads():
    from gearcad.cli import COMMANDS

    assert all(w in COMMANDS["render"][1] for w in ("STL", "STEP", "glTF"))
    assert "STL, STEP or glTF" in GUIDE.split("### `gearcad render`")[1].split("\n\n")[1]


def test_one_error_prefix(reference_path, tmp_path, capsys, monkeypatch):
    assert main(["check", str(reference_path), "--angles", "1"]) == 2      # argparse
    assert capsys.readouterr().err.startswith("gearcad: error: ")
    assert main(["check", str(tmp_path / "none.toml")]) == 2               # our own error
    assert capsys.readouterr().err.startswith("gearcad: error: ")
    assert main(["nosuch"]) == 2
    assert capsys.readouterr().err.startswith("gearcad: error: ")


def test_ds_has_one_definition():
    from gearcad.checks.report import design_rows
    from gearcad.core.schema import SECTIONS

    theory = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    definition = "distance from the neutral line to the root line"
    assert f"| `ds` | `tooth.ds` | {definition} |" in theory
    assert SECTIONS["tooth"]["ds"].doc.startswith(definition)
    assert f"| `ds` | float | required | {definition}" in GUIDE

    class T:
        def __getattr__(self, k):
            return 0.1

    class D:
        module = z1 = z2 = ratio = lobes = w0 = r_m = 1
        model = "cosine"
        tooth = T()

    label = next(r[0] for r in design_rows(D()) if "ds" in r[0])
    assert definition in label
    for path in [*(ROOT / "docs").glob("*.md"), *(ROOT / "gearcad" / "checks").glob("*.py"),
                 ROOT / "gearcad" / "core" / "schema.py", ROOT / "README.md"]:
        assert "half-thickness" not in path.read_text(encoding="utf-8"), path


def test_guide_lists_the_report_as_the_page_shows_it():
    """The guide's check/ file list names every figure of the page, and its account of the
    page follows the page's own order of sections."""
    from gearcad.checks.report import FIGURE_TITLES, PAGE_SECTIONS

    row = next(ln for ln in GUIDE.splitlines() if ln.startswith("| `report.html` |"))
    order = [row.index(s) for s in PAGE_SECTIONS]
    assert order == sorted(order), (PAGE_SECTIONS, row)
    pngs = next(ln for ln in GUIDE.splitlines() if ln.startswith("| `interference_map.png`"))
    files = {"animation": "mesh_animation.gif"}
    assert {files.get(k, f"{k}.png") for k in FIGURE_TITLES} == \
        set(re.findall(r"`(\w+\.(?:png|gif))`", pngs))


def test_page_sections_in_the_documented_order(tmp_path):
    """PAGE_SECTIONS is the order write_html gives the page."""
    from gearcad.checks import report as rep

    summary = {"verdict": "meshes", "verdict_text": "The set meshes.", "rule": "r",
               "coning_verdict": "not run", "mesh_3d": "not run", "min_clearance": 1e-4,
               "max_penetration": 0.0, "penetration_tolerance": 1e-4, "worst": {},
               "interfering_pairs": 0, "interfering_pairs_beyond_tolerance": 0,
               "teeth_in_contact_min": 1, "teeth_in_contact_max": 2, "cautions": ["w"]}
    report = {"name": "x", "cs_principle": "exact", "settings": {"angles": 3, "teeth": 4},
              "summary": summary, "warnings": ["w"], "backlash": []}
    html = rep.write_html(tmp_path / "r.html", report, {}, design=None).read_text()
    heads = re.findall(r"<h2>(.*?)</h2>", html)
    assert heads == [s for s in rep.PAGE_SECTIONS if s in heads]
    box = re.search(r"<div class='verdict (\w+)' id='verdict'>(.*?)</div>", html, re.S)
    assert box.group(1) == "warn" and "<li>w</li>" in box.group(2)
    assert html.index("id='verdict'") < html.index("Key figures")
