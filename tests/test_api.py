"""The Python API: round trips of the design, and the API's results against the CLI's files."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gearcad
from gearcad.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_design_round_trip(reference_path):
    d = gearcad.load_design(reference_path)
    back = gearcad.Design.from_dict(d.to_dict())
    assert back == d
    assert back.to_dict() == d.to_dict()
    # to_dict is a copy: changing it does not change the design
    t = d.to_dict()
    t["gear"]["module"] = 1.0
    assert d.module != 1.0


def test_replace_validates_and_changes_only_what_it_names(reference_design):
    d = reference_design
    v = d.replace(name="k12", kappa=1.2)
    assert v.name == "k12"
    assert v.w0 == pytest.approx(1.2 * d.w0)
    assert (v.tooth, v.module, v.z1, v.z2) == (d.tooth, d.module, d.z1, d.z2)
    t = d.replace(tooth={"g1_tolerance": 1e-3})
    assert t.g1_tolerance == 1e-3 and t.tooth == d.tooth
    with pytest.raises(gearcad.DesignError, match="face_width: ambiguous"):
        d.replace(face_width=5.0)
    with pytest.raises(gearcad.DesignError, match="no_such_key: unknown"):
        d.replace(no_such_key=1)
    with pytest.raises(gearcad.DesignError, match="gear.module"):
        d.replace(module=-1.0)


def test_results_are_frozen(exact_analysis):
    with pytest.raises(dataclasses.FrozenInstanceError):
        exact_analysis.principle = "approximate"


def test_check_result_matches_the_command(reference_path, exact_analysis, tmp_path):
    r = gearcad.check(exact_analysis, angles=9, coning=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.verdict = "meshes"
    assert r.verdict in ("meshes", "interferes")
    assert r.max_penetration == pytest.approx(max(0.0, -r.min_clearance), abs=0)
    main(["check", str(reference_path), "--out", str(tmp_path), "--angles", "9", "--no-3d",
          "--no-coning"])
    rep = json.loads((tmp_path / exact_analysis.design.name / "check" / "report.json")
                     .read_text())
    assert rep["summary"]["min_clearance"] == pytest.approx(r.min_clearance, abs=1e-12)
    assert rep["summary"]["verdict"] == r.verdict
    assert json.loads(r.to_json())["summary"]["worst"] == r.worst


def test_build_volumes_equal_the_cli_step_files(reference_path, exact_analysis, tmp_path):
    pytest.importorskip("build123d")
    from build123d import import_step

    parts = gearcad.build(exact_analysis)
    main(["build", str(reference_path), "--out", str(tmp_path), "--formats", "step"])
    folder = tmp_path / exact_analysis.design.name
    rec = json.loads((folder / "design.json").read_text())
    for name, vol in parts.volumes().items():
        assert rec["solids"][name]["volume_mm3"] == pytest.approx(vol, rel=1e-9)
    back = import_step(folder / "circular_spline.step")
    assert back.volume == pytest.approx(parts.circular_spline.volume, rel=1e-6)
    # the part's own exporter writes the same solid
    own = parts.circular_spline.export_step(tmp_path / "cs.step")
    assert import_step(own).volume == pytest.approx(parts.circular_spline.volume, rel=1e-6)


def readme_script() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- api-example -->\s*```python\n(.*?)```", text, re.S)
    assert m, "README.md has no API example block"
    return m.group(1)


def test_readme_api_script_runs(tmp_path):
    pytest.importorskip("build123d")
    (tmp_path / "templates").symlink_to(ROOT / "templates")
    script = tmp_path / "example.py"
    script.write_text(readme_script())
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "out" / "hd20-i80-k105"
    assert (out / "circular_spline.step").stat().st_size > 1000
    assert (out / "flexspline.stl").stat().st_size > 1000
    assert "verdict" in proc.stdout


def test_cli_help_lists_every_command_and_every_option_has_help():
    import argparse

    from gearcad.cli import COMMANDS, _parser

    proc = subprocess.run([sys.executable, "-m", "gearcad", "--help"], capture_output=True,
                          text=True, check=True)
    for name in COMMANDS:
        assert re.search(rf"^\s+{name}\b", proc.stdout, re.M), name
    version = subprocess.run([sys.executable, "-m", "gearcad", "--version"],
                             capture_output=True, text=True, check=True).stdout
    assert version.strip() == f"gearcad {gearcad.__version__}"
    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{cmd} {a.option_strings or a.dest}" for cmd, sp in sub.choices.items()
               for a in sp._actions
               if not isinstance(a, argparse._HelpAction) and not a.help]
    assert not missing, missing


def test_the_executable_ends_with_the_commands_status_after_output_threads_and_exit_handlers(
        tmp_path):
    """``gearcad.cli.console`` ends the process without the interpreter's teardown: the exit
    status is the command's, text still in the buffers reaches the pipe, a thread pool left
    open is stopped (its workers would wait for work forever), a thread that is not a daemon
    finishes its work and the exit handlers run (a pool or a child process closed in one would
    otherwise be left behind)."""
    marks = tmp_path / "marks"
    script = f"""
import atexit, sys, threading, time
from concurrent.futures import ThreadPoolExecutor
import gearcad.cli as cli

POOLS = []

def work():
    time.sleep(0.3)
    open({str(marks)!r}, "a").write("thread ")

def command():
    POOLS.append(ThreadPoolExecutor(2))       # a pool left open: its workers wait for work
    POOLS[0].submit(time.sleep, 0.01).result()
    threading.Thread(target=work).start()
    atexit.register(lambda: open({str(marks)!r}, "a").write("atexit"))
    sys.stdout.write("no newline at the end")
    return 3

cli.main = command
cli.console()
raise SystemExit("console() returned")
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # buffered output
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 3, proc.stderr
    assert proc.stdout == "no newline at the end"
    assert marks.read_text() == "thread atexit"
