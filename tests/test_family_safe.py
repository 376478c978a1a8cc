"""Failure-safe families: earlier member outputs stay until their replacement is complete (a
rerun that fails, times out or is interrupted loses nothing, and the manifest describes the
folders on disk); on a Dask cluster an interrupt stops the members running on the workers and
two clients running the same member on one scheduler each get their own task; the console's
summary line, ``summary.csv`` and the member templates say what they mean."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import pytest

from gearcad.family.executors import _descendants
from gearcad.family.runner import RECORD

FAST = ["--skip-build", "--skip-check", "--samples", "201"]
MEMBERS = ("a", "b", "c")


def _interrupt_when(proc, ready, limit: float, poll: float = 0.05, settle: float = 0.0) -> str:
    """Ctrl-C to ``proc`` once ``ready()`` holds (within ``limit`` s, the process still
    running), ``settle`` s later; its stderr. The process is killed if it outlives the test."""
    try:
        deadline = time.monotonic() + limit
        while not ready():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(poll)
        time.sleep(settle)
        proc.send_signal(signal.SIGINT)
        return proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()

def _family(tmp_path: Path, reference_path: Path, members=MEMBERS) -> Path:
    p = tmp_path / "fam.toml"
    p.write_text(f'[family]\nname = "fam"\nbase = "{reference_path.as_posix()}"\n'
                 + "".join(f'[[member]]\nname = "{m}"\n' for m in members))
    return p


def _cmd(fam: Path, out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "gearcad", "family", str(fam), "--out", str(out), *extra]


def _tree(root: Path) -> dict:
    return {str(f.relative_to(root)): f.read_bytes() for f in sorted(root.rglob("*"))
            if f.is_file()}


def _record_hash(folder: Path) -> str:
    return json.loads((folder / RECORD).read_text())["hash"]


def _assert_manifest_describes_the_folders(root: Path) -> None:
    """Every manifest row of a completed member names the record in that member's folder."""
    rows = json.loads((root / "manifest.json").read_text())["members"]
    for row in rows:
        folder = root / row["name"]
        assert (folder / "result.json").is_file(), row["name"]
        assert _record_hash(folder)[:16] == row["design_hash"], row["name"]
    csv_rows = {r["name"]: r for r in csv.DictReader(open(root / "manifest.csv"))}
    assert {n: r["design_hash"] for n, r in csv_rows.items()} == \
        {r["name"]: r["design_hash"] for r in rows}


@pytest.fixture
def finished(tmp_path, reference_path):
    """A family of three light members run once to the end."""
    fam = _family(tmp_path, reference_path)
    out = tmp_path / "out"
    r = subprocess.run(_cmd(fam, out, *FAST, "--jobs", "2"), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return fam, out, out / "fam"


def test_a_forced_rerun_that_fails_keeps_the_earlier_outputs(finished):
    fam, out, root = finished
    before = {m: _tree(root / m) for m in MEMBERS}
    r = subprocess.run(_cmd(fam, out, *FAST, "--jobs", "2", "--force", "--timeout", "0.3"),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    rows = json.loads((root / "manifest.json").read_text())["members"]
    assert [row["status"] for row in rows] == ["TIMEOUT"] * 3
    assert all("earlier outputs kept" in row["message"] for row in rows)
    for m in MEMBERS:                      # the complete earlier outputs are all there
        assert _tree(root / m) == before[m], m
    assert not [n for n in os.listdir(root) if ".gearcad-" in n]   # no temporaries left
    # and they are still valid: the next run reuses every one of them
    r = subprocess.run(_cmd(fam, out, *FAST, "--jobs", "2"), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and "0 to run, 3 reused" in r.stdout, r.stdout + r.stderr
    _assert_manifest_describes_the_folders(root)


def test_an_interrupted_rerun_keeps_every_member_not_yet_replaced(finished):
    """Other run options (every hash changes), Ctrl-C once the first member is replaced: the
    members not yet replaced keep their earlier folders, and the manifest rows describe the
    folders as they are."""
    fam, out, root = finished
    before = {m: _tree(root / m) for m in MEMBERS}
    old = {m: _record_hash(root / m) for m in MEMBERS}
    proc = subprocess.Popen(_cmd(fam, out, "--skip-build", "--skip-check", "--samples", "211",
                                 "--jobs", "1"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    def a_replaced():
        try:
            return _record_hash(root / "a") != old["a"]
        except (OSError, ValueError):
            return False                 # being replaced right now
    err = _interrupt_when(proc, a_replaced, 240, poll=0.02)
    assert proc.returncode == 130, err
    replaced = [m for m in MEMBERS if _record_hash(root / m) != old[m]]
    assert replaced[0] == "a" and "c" not in replaced
    for m in MEMBERS:
        if m not in replaced:
            assert _tree(root / m) == before[m], m       # untouched
    assert not [n for n in os.listdir(root) if ".gearcad-" in n]
    _assert_manifest_describes_the_folders(root)
    rows = {r["name"]: r for r in json.loads((root / "manifest.json").read_text())["members"]}
    assert rows["a"]["design_hash"] != old["a"][:16]
    assert rows["c"]["design_hash"] == old["c"][:16]


def test_an_interrupt_right_after_a_member_is_installed_is_in_the_manifest(finished,
                                                                           monkeypatch):
    """The interrupt lands the moment the first member's new folder is in place, before its
    outcome is counted (as a Ctrl-C held during the folder's replacement does): the manifest
    row of that member describes the new folder, the others their earlier ones."""
    from gearcad.cli import main
    from gearcad.family import runner

    fam, out, root = finished
    old = {m: _record_hash(root / m) for m in MEMBERS}
    real = runner.install_member

    def then_interrupt(stage, out_root, name):
        real(stage, out_root, name)
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "install_member", then_interrupt)
    assert main(["family", str(fam), "--out", str(out), "--skip-build", "--skip-check",
                 "--samples", "211", "--jobs", "1"]) == 130
    replaced = [m for m in MEMBERS if _record_hash(root / m) != old[m]]
    assert replaced == ["a"]
    _assert_manifest_describes_the_folders(root)
    info = json.loads((root / "manifest.json").read_text())
    assert info["run"]["interrupted"] and "a" not in info["run"]["members_not_run"]


# ---------------------------------------------------------------------------------------------
# Dask: an in-process scheduler and worker on the loopback interface


@pytest.fixture
def scheduler():
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                       protocol="tcp://", host="127.0.0.1",
                                       dashboard_address=None, silence_logs=logging.ERROR)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close(timeout=30)


def _member_processes() -> list[int]:
    """The ``gearcad run`` processes the in-process worker started."""
    out = []
    for pid in _descendants(os.getpid()):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"gearcad" in cmd and b"run" in cmd:
            out.append(pid)
    return out


def test_two_clients_on_one_scheduler_each_get_their_own_member(tmp_path, reference_path,
                                                                scheduler):
    fam = _family(tmp_path, reference_path, ("a",))
    outs = [tmp_path / "one", tmp_path / "two"]
    results = {}

    def go(out):
        results[out] = subprocess.run(_cmd(fam, out, *FAST, "--scheduler", scheduler),
                                      capture_output=True, text=True, timeout=300)

    threads = [threading.Thread(target=go, args=(o,)) for o in outs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for out in outs:
        r = results[out]
        assert r.returncode == 0, r.stdout + r.stderr
        res = json.loads((out / "fam" / "a" / "result.json").read_text())
        assert Path(res["out"]).resolve() == (out / "fam" / "a").resolve()
        assert str(out.resolve()) in (out / "fam" / "a.log").read_text()


def test_ctrl_c_stops_the_members_running_on_a_cluster(tmp_path, reference_path, scheduler):
    """The members run on a worker of a scheduler the family did not start: Ctrl-C cancels
    them, the member processes on the worker stop, and nothing is written for them."""
    fam = _family(tmp_path, reference_path, ("a", "b"))
    out = tmp_path / "out"
    proc = subprocess.Popen(_cmd(fam, out, "--skip-build", "--no-3d", "--skip-load",
                                 "--samples", "201",
                                 "--angles", "181", "--scheduler", scheduler),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # both members run on the worker
    err = _interrupt_when(proc, lambda: len(_member_processes()) >= 2, 120, settle=0.5)
    assert proc.returncode == 130, err
    t0 = time.monotonic()
    while _member_processes() and time.monotonic() - t0 < 10:
        time.sleep(0.05)
    assert not _member_processes(), "the members go on running on the worker"
    time.sleep(0.5)
    root = out / "fam"
    assert sorted(os.listdir(root)) == ["a.toml", "b.toml"]


# ---------------------------------------------------------------------------------------------
# words


def _row(status, verdict=""):
    return {"name": status.lower(), "status": status, "verdict": verdict}


def test_the_summary_line_says_how_many_mesh_warn_interfere_and_fail():
    from gearcad.family.manifest import outcome_text

    rows = [_row("OK", "meshes"), *[_row("WARNINGS", "meshes")] * 3,
            _row("INTERFERENCE", "interferes")]
    assert outcome_text(rows) == ("4 of 5 mesh (3 of them with warnings), 1 interferes, "
                                  "0 failed")
    rows = [_row("OK", "meshes"), _row("TIMEOUT"), _row("INVALID_INPUT"), _row("OK"),
            _row("WARNINGS")]
    assert outcome_text(rows) == ("1 of 5 mesh (0 of them with warnings), 0 interfere, "
                                  "2 failed (1 INVALID_INPUT, 1 TIMEOUT), 2 not checked "
                                  "(1 of them with warnings)")


def test_summary_csv_names_the_tolerance_and_the_warnings(tmp_path, reference_path):
    from gearcad.family.manifest import member_row, write_manifest
    from gearcad.family.members import load_family

    m = load_family(_family(tmp_path, reference_path, ("a",))).members[0]
    result = {"check": {"summary": {"verdict": "meshes", "max_penetration": 1e-5,
                                    "penetration_tolerance": 1.07e-4}}}
    rec = {"status": "WARNINGS", "hash": "0" * 64, "message": "",
           "warnings": ["near-conforming contact", "flank 1.2 um off"]}
    row = member_row(m, rec, result, ())
    out = tmp_path / "o"
    out.mkdir()
    fam = load_family(tmp_path / "fam.toml")
    write_manifest(out, fam, [row], [rec], {})
    (s,) = csv.DictReader(open(out / "summary.csv"))
    assert s["penetration_tolerance_um"] == "0.107"
    assert s["warnings"] == "2"
    assert s["warning_text"] == "near-conforming contact | flank 1.2 um off"


def test_member_templates_have_no_empty_sections_and_round_trip(tmp_path, reference_path):
    from gearcad.family.members import load_family
    from gearcad.family.runner import member_toml
    from gearcad.files.templates import load_design

    fam = load_family(reference_path.parent / "hd-i80-family.toml")
    for m in fam.members:
        text = member_toml(fam, m)
        data = tomllib.loads(text)
        empty = [k for k, v in data.items() if isinstance(v, dict) and not v]
        assert not empty, (m.name, empty)
        p = tmp_path / f"{m.name}.toml"
        p.write_text(text)
        assert load_design(p) == m.design


def test_members_run_with_the_template_angles_unless_the_family_sets_them(tmp_path):
    """``gearcad family`` passes ``--angles`` to its members only when given; otherwise each
    member's own ``[check] angles`` decides, as ``gearcad run`` has it."""
    from pathlib import Path

    from gearcad.family.executors import member_command

    opts = {"principle": "exact", "samples": 401, "formats": "step", "angles": None}
    assert "--angles" not in member_command(Path("m.toml"), tmp_path, opts)
    cmd = member_command(Path("m.toml"), tmp_path, {**opts, "angles": 31})
    assert cmd[cmd.index("--angles") + 1] == "31"
