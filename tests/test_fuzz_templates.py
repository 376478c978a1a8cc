"""The template fuzzer: 300 seeded mutations of the reference template, each run through the
command line up to the analysis. Each must end in a report (exit 0) or in one line on stderr
with exit 2: no traceback, no file outside the output root, nothing left by a refused input."""

import importlib.util
import tomllib
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz_templates.py"


@pytest.fixture(scope="module")
def fuzz():
    spec = importlib.util.spec_from_file_location("fuzz_templates", FUZZ)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mutants_differ_from_the_reference_and_cover_every_kind(fuzz):
    text, _ = fuzz.reference()
    kinds = set()
    for kind, mutant in fuzz.mutations(len(fuzz.KINDS) * 3, seed=7):
        kinds.add(kind)
        assert mutant != text and mutant != text.encode()
    assert kinds == set(fuzz.KINDS)


def test_the_same_seed_gives_the_same_mutants(fuzz):
    a = list(fuzz.mutations(40, seed=3))
    b = list(fuzz.mutations(40, seed=3))
    c = list(fuzz.mutations(40, seed=4))
    assert a == b and a != c


def test_300_mutations_end_in_a_report_or_one_line(fuzz, tmp_path):
    counts, problems = fuzz.campaign(300, 1, tmp_path)
    assert sum(counts.values()) == 300
    assert not problems, problems[:5]
    assert counts["FAILED"] == 0
    # the campaign exercises both outcomes and many distinct refusals
    assert counts["accepted"] >= 10
    refused_classes = [c for c in counts if c not in ("accepted", "FAILED")]
    assert len(refused_classes) >= 8, counts


def test_an_accepted_mutant_wrote_its_analysis_inside_the_root(fuzz, tmp_path):
    text, raw = fuzz.reference()
    mutant = fuzz._dump(dict(raw, name="fuzzed-ok"))
    r = fuzz.run_one("bad_name", mutant, tmp_path / "box" / "work")
    assert r["rc"] == 0 and r["problem"] is None
    written = tmp_path / "box" / "work" / "out" / "fuzzed-ok" / "analysis.json"
    assert written.is_file()


def test_the_improper_outcomes_are_caught(fuzz, tmp_path, monkeypatch):
    """The campaign's own check: a command that writes outside the root or raises is flagged."""
    import gearcad.cli

    def escape(argv):
        (Path.cwd().parent / "escaped.txt").write_text("x")
        return 0

    monkeypatch.setattr(gearcad.cli, "main", escape)
    r = fuzz.run_one("zero", "name = 'x'\n", tmp_path / "a" / "work")
    assert r["problem"] and "outside the output root" in r["problem"]

    def crash(argv):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(gearcad.cli, "main", crash)
    r = fuzz.run_one("zero", "name = 'x'\n", tmp_path / "b" / "work")
    assert r["problem"].startswith("traceback") and r["class"] == "FAILED"


def test_the_reference_itself_is_accepted(fuzz):
    text, raw = fuzz.reference()
    assert tomllib.loads(text) == raw
