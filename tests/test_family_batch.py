"""A family batch end to end: a sweep of six members and an invalid one, resume after a kill,
a hanging member stopped by its timeout, the process pool and a Dask LocalCluster giving the
same manifest. The members are light (no solids, no 3D check, few angles and samples)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gearcad.family.executors import run_command
from gearcad.family.manifest import COMPLETED, TIMING_COLUMNS
from gearcad.family.runner import RECORD, classify, member_warnings

LIGHT = ["--skip-build", "--no-3d", "--skip-load", "--angles", "15", "--samples", "201"]
SWEPT = [f"i{r}-k{k}" for r in (50, 80, 100) for k in ("1", "1.05")]


def _family_file(tmp_path: Path, reference_path: Path) -> Path:
    p = tmp_path / "batch.toml"
    p.write_text(f'[family]\nname = "batch"\nbase = "{reference_path.as_posix()}"\n'
                 '[sweep]\nname = "i{ratio}-k{kappa}"\nratio = [50, 80, 100]\n'
                 '"wave_generator.kappa" = [1.0, 1.05]\n'
                 '[[member]]\nname = "bad"\ntooth = { Xa = 0.9 }\n')
    return p


def _gearcad_family(fam: Path, out: Path, *extra, timeout=600):
    return subprocess.run([sys.executable, "-m", "gearcad", "family", str(fam), "--out",
                           str(out), *LIGHT, *extra], capture_output=True, text=True,
                          timeout=timeout)


def _rows(root: Path) -> list[dict]:
    """The manifest rows without the timing columns."""
    data = json.loads((root / "manifest.json").read_text())
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in data["members"]]


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory, reference_path):
    tmp = tmp_path_factory.mktemp("family-pool")
    fam = _family_file(tmp, reference_path)
    r = _gearcad_family(fam, tmp / "out", "--jobs", "2")
    return fam, tmp / "out" / "batch", r


def test_sweep_family_reports_the_invalid_member(pool_run):
    fam, root, r = pool_run
    assert r.returncode == 1, r.stdout + r.stderr       # one member failed, cleanly
    rows = {row["name"]: row for row in csv.DictReader(open(root / "manifest.csv"))}
    assert list(rows) == SWEPT + ["bad"]
    assert rows["bad"]["status"] == "INVALID_INPUT"
    assert "member 'bad': tooth.Xa" in rows["bad"]["message"]
    assert "bad: INVALID_INPUT: member 'bad': tooth.Xa" in r.stdout
    for name in SWEPT:
        row = rows[name]
        assert row["status"] in COMPLETED, (name, row["message"])
        result = json.loads((root / name / "result.json").read_text())
        log = (root / f"{name}.log").read_text()
        verdict = result["check"]["summary"]["verdict"]
        # the status follows the member's own verdict and warnings
        assert row["verdict"] == verdict
        assert (row["status"] == "INTERFERENCE") == verdict.startswith("interf")
        n_warn = len(member_warnings(result, log))
        assert int(row["warnings"]) == n_warn
        if not verdict.startswith("interf"):
            assert row["status"] == ("WARNINGS" if n_warn else "OK")
        pen = result["check"]["summary"]["max_penetration"]
        assert float(row["max_penetration_um"]) == pytest.approx(pen * 1e3, abs=6e-4)
        back = min(b[k] for b in result["check"]["backlash"]
                   for k in ("backlash_right", "backlash_left") if b[k] is not None)
        assert float(row["min_backlash_um"]) == pytest.approx(back * 1e3, abs=6e-4)
        if row["status"] != "OK":        # every member that is not OK says so on the console
            assert f"  {name}: {row['status']}" in r.stdout
    # swept values and derived values in the row, units in the column names
    assert rows["i100-k1.05"]["ratio"] == "100" and rows["i100-k1.05"][
        "wave_generator.kappa"] == "1.05"
    assert float(rows["i100-k1.05"]["module_mm"]) == pytest.approx(0.254)
    assert float(rows["i100-k1.05"]["w0_mm"]) == pytest.approx(1.05 * 0.254)
    summary = {row["name"]: row for row in csv.DictReader(open(root / "summary.csv"))}
    assert {k: v["status"] for k, v in summary.items()} == \
        {k: v["status"] for k, v in rows.items()}
    assert (root / "family.png").read_bytes()[:4] == b"\x89PNG"
    assert " of 7 mesh (" in r.stdout.splitlines()[-1] and ", 1 failed (1 INVALID_INPUT)" \
        in r.stdout.splitlines()[-1]


def test_member_templates_rerun_alone(pool_run):
    from gearcad.files.templates import load_design
    from gearcad.family.members import load_family

    fam, root, _ = pool_run
    for m in load_family(fam).members:
        if m.design is not None:
            again = load_design(root / f"{m.name}.toml")
            assert again == m.design


def test_killed_batch_resumes_on_a_dask_cluster_as_if_never_interrupted(tmp_path, pool_run,
                                                                         reference_path):
    """Killed part way on the process pool, completed on a Dask LocalCluster: the finished
    members are not run again, and manifest and output tree equal the uninterrupted pool
    run's."""
    fam = _family_file(tmp_path, reference_path)
    out = tmp_path / "out"
    root = out / "batch"
    cmd = [sys.executable, "-m", "gearcad", "family", str(fam), "--out", str(out), *LIGHT,
           "--jobs", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while len(list(root.glob(f"*/{RECORD}"))) < 2:
            assert proc.poll() is None, "the batch ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)        # the runner and the member it runs
        proc.wait()
    assert not (root / "manifest.json").exists()
    finished = {p.parent.name: (p.stat().st_mtime_ns,
                                (p.parent / "result.json").stat().st_mtime_ns)
                for p in root.glob(f"*/{RECORD}")}
    assert 2 <= len(finished) < 6

    pytest.importorskip("distributed")
    r = _gearcad_family(fam, out, "--scheduler", "local:2")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Dask LocalCluster, 2 workers" in r.stdout
    assert f"{6 - len(finished)} to run, {len(finished)} reused" in r.stdout
    for name, stamps in finished.items():             # not run again
        assert (root / name / RECORD).stat().st_mtime_ns == stamps[0]
        assert (root / name / "result.json").stat().st_mtime_ns == stamps[1]
    assert _rows(root) == _rows(pool_run[1])          # as if never interrupted

    def tree(p):
        return sorted(str(f.relative_to(p)) for f in p.rglob("*") if f.is_file())

    assert tree(root) == tree(pool_run[1])
    # members run on a worker name the client's tree, not the worker's scratch folder
    for name in set(SWEPT) - set(finished):
        res = json.loads((root / name / "result.json").read_text())
        assert Path(res["out"]).resolve() == (root / name).resolve()
        assert str(root.resolve()) in (root / f"{name}.log").read_text()

    # an incomplete member output: that member (only) runs again
    (root / SWEPT[0] / "check" / "report.json").unlink()
    r = _gearcad_family(fam, out, "--jobs", "2")
    assert "1 to run, 5 reused" in r.stdout, r.stdout
    assert _rows(root) == _rows(pool_run[1])


def test_a_hanging_process_is_stopped_by_its_timeout(tmp_path):
    """A member that hangs, with a process of its own that hangs too: both are stopped."""
    pid_file = tmp_path / "pid"
    code = ("import os, subprocess, sys, time; "
            "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)']); "
            f"open({str(pid_file)!r}, 'w').write(f'{{os.getpid()}} {{c.pid}}'); "
            "print('working ...', flush=True); time.sleep(600)")
    stages = []
    out = run_command([sys.executable, "-c", code], timeout=2.0, on_line=stages.append)
    assert out["timed_out"] and out["rc"] == -signal.SIGKILL
    assert stages == ["working ..."] and "working" in out["log"]
    member, child = map(int, pid_file.read_text().split())
    with pytest.raises(ProcessLookupError):
        os.kill(member, 0)
    time.sleep(0.2)                  # the orphan is reaped by init once killed
    state = Path(f"/proc/{child}/stat")
    assert not state.exists() or state.read_text().rsplit(")", 1)[1].split()[0] == "Z"


def test_a_member_past_its_timeout_is_tagged(tmp_path, reference_path):
    fam = tmp_path / "slow.toml"
    fam.write_text(f'[family]\nname = "slow"\nbase = "{reference_path.as_posix()}"\n'
                   '[[member]]\nname = "a"\n')
    r = _gearcad_family(fam, tmp_path / "out", "--timeout", "0.2")
    assert r.returncode == 1, r.stdout + r.stderr
    row = json.loads((tmp_path / "out" / "slow" / "manifest.json").read_text())["members"][0]
    assert row["status"] == "TIMEOUT" and "no result within 0.2 s" in row["message"]
    assert not (tmp_path / "out" / "slow" / "a" / RECORD).exists()


def test_outcomes_are_classified(tmp_path):
    d = tmp_path / "m"
    d.mkdir()
    rec, _ = classify({"rc": 3, "log": ""}, d, 10)
    assert rec["status"] == "INTERFERENCE"                  # exit 3: a run that completed
    (d / "result.json").write_text(json.dumps(
        {"name": "m", "check": {"summary": {"verdict": "meshes", "max_penetration": 0.0}},
         "warnings": ["ill-conditioned fit", "flank 1.2 um from the exact conjugate"]}))
    rec, _ = classify({"rc": 0, "log": "warning: something else\n"}, d, 10)
    assert rec["status"] == "WARNINGS" and rec["warnings"] == [
        "ill-conditioned fit", "flank 1.2 um from the exact conjugate"]
    rec, _ = classify({"rc": 2, "log": "gearcad: error: x",
                       "status_file": json.dumps({"status": "SOLVE_FAILED",
                                                  "message": "no contact"})}, d, 10)
    assert (rec["status"], rec["message"]) == ("SOLVE_FAILED", "no contact")
    rec, _ = classify({"rc": -9, "log": ""}, d, 10)
    assert rec["status"] == "CRASH" and "signal 9" in rec["message"]


def test_stages_are_read_from_the_member_progress_lines():
    from gearcad.family.executors import stage_of

    assert stage_of("[1/3] conjugate analysis (exact) ...") == "[1/3] conjugate analysis (exact)"
    assert stage_of("  check: 2D sweep, 160 teeth x 31 WG angles x 2 flanks ...") == \
        "check: 2D sweep, 160 teeth x 31 WG angles x 2 flanks"
    assert stage_of("  wrote out/a/analysis.json, out/a/conjugate.png") is None
    assert stage_of("done in 4.0 s: out/a") is None
