"""The main job's schedule: the solids worker started before the analysis, the report drawn
while the solids are exported, the CAD kernel loaded without scikit-learn. Each faster path is
compared with the plain one."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("build123d")


def _fresh_python(code: str):
    """``code`` run in a fresh interpreter; it must succeed."""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


def test_build123d_loads_without_scikit_learn_and_its_dbscan_still_works():
    code = ("import sys, gearcad.solids.parts\n"
            "assert 'build123d' in sys.modules and 'sklearn' not in sys.modules\n"
            "import build123d.brep_from_stl as b\n"
            "d = b.DBSCAN(eps=0.5, min_samples=1)\n"
            "from sklearn.cluster import DBSCAN\n"
            "assert isinstance(d, DBSCAN)\n"
            "import numpy as np\n"
            "print(d.fit(np.array([[0.0], [0.1], [5.0]])).labels_.tolist())\n")
    r = _fresh_python(code)
    assert r.stdout.strip() == "[0, 0, 1]"


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def _without_timings(path):
    rec = json.loads(path.read_text())
    rec.pop("timings_s", None)
    rec.pop("paths", None)
    return rec


def test_the_worker_started_early_writes_what_the_sequential_job_writes(reference_design,
                                                                       tmp_path):
    from gearcad.api import run

    design = reference_design.replace(name="sched")
    out = {}
    for parallel in (True, False):
        d = tmp_path / str(parallel) / design.name
        res = run(design, d, formats=("dxf",), angles=24, run_3d=False, progress=None,
                  parallel=parallel)
        out[parallel] = (d, res)
    (da, ra), (db, rb) = out[True], out[False]
    assert _tree(da) == _tree(db)
    assert {p for p in _tree(da)} >= {"analysis.json", "design.json", "profiles.dxf",
                                      "check/report.json", "check/report.html"}
    for name in ("analysis.json", "check/report.json"):
        assert _without_timings(da / name) == _without_timings(db / name), name
    ja, jb = _without_timings(da / "design.json"), _without_timings(db / "design.json")
    assert ja == jb
    assert ra["check"]["summary"] == rb["check"]["summary"]
    assert sorted(ra["build"]) == sorted(rb["build"])


def test_a_failed_build_leaves_no_report(reference_design, tmp_path, monkeypatch):
    from gearcad.api import run
    from gearcad.core.errors import BuildError
    import gearcad.solids.build as B

    def broken(design, *args, **kwargs):
        raise BuildError(f"{design.name}: the kernel refused the rim (test)")

    monkeypatch.setattr(B, "build_all", broken)     # the fork inherits it
    d = tmp_path / "failed"
    with pytest.raises(BuildError, match="refused the rim"):
        run(reference_design.replace(name="failed"), d, formats=("dxf",), angles=24,
            run_3d=False, progress=None)
    assert not (d / "check").exists()
    assert not [p for p in tmp_path.rglob("*") if "tmp" in p.name or p.name.startswith(".")]


def test_parts_built_in_two_processes_give_the_same_files(tmp_path, monkeypatch):
    """The split build writes what the sequential one writes; its assembly is composed by the
    second half (the first half's way to it is made to fail here)."""
    from designs import corner_designs
    from gearcad.core.analysis import analyze
    from gearcad.solids import build as B
    from test_speed_paths import _step_text

    def not_here(*_):
        raise AssertionError("the assembly was not composed by the second half")

    design = corner_designs()[7]
    a = analyze(design)
    out = {}
    for parallel in (True, False):
        d = tmp_path / str(parallel) / design.name
        if parallel:
            monkeypatch.setattr(B, "write_assembly_step", not_here)
        else:
            monkeypatch.undo()
        B.build_all(design, a, d, formats=("step", "stl", "dxf"), progress=None,
                    parallel=parallel)
        out[parallel] = d
    names = _tree(out[True])
    assert names == _tree(out[False])
    assert "assembly.step" in names and "circular_spline.stl" in names
    for n in names:
        x, y = (out[True] / n).read_bytes(), (out[False] / n).read_bytes()
        if n == "design.json":
            assert _without_timings(out[True] / n) == _without_timings(out[False] / n)
        elif n.endswith(".step"):
            assert _step_text(x) == _step_text(y), n
        elif n.endswith((".stl", ".dxf")):
            assert x == y, n


def test_a_fork_keeps_off_the_thread_pool_only_when_the_kernel_was_loaded():
    """OCCT's pool threads do not survive a fork: a child of a process with the kernel loaded
    must not use the pool (it would wait for ever); a child forked before keeps it."""
    code = ("import multiprocessing as mp\n"
            "from gearcad.solids.imports import pool_allowed\n"
            "def report(q): q.put(pool_allowed())\n"
            "def child():\n"
            "    q = mp.get_context('fork').SimpleQueue()\n"
            "    p = mp.get_context('fork').Process(target=report, args=(q,)); p.start(); p.join()\n"
            "    return q.get()\n"
            "before = child()\n"
            "import gearcad.solids.kernel\n"
            "print(before, child(), pool_allowed())\n")
    r = _fresh_python(code)
    assert r.stdout.split() == ["True", "False", "True"]
