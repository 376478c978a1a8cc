"""Interrupted and concurrent runs: SIGINT or SIGTERM in the middle of a build or a run leaves
the output root as it was; what a SIGKILL leaves is undone by the next run; two builds of one
design at once leave one complete folder."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gearcad.files import outputs

NAME = "hd20-i80-published"
pytest.importorskip("build123d")


@pytest.fixture
def small(reference_path, tmp_path):
    """The reference design with 60/62 teeth: the same tooth, solids built in a third of the
    time."""
    text = reference_path.read_text()
    for a, b in (("z_flexspline = 160", "z_flexspline = 60"),
                 ("z_circular_spline = 162", "z_circular_spline = 62")):
        assert a in text
        text = text.replace(a, b)
    p = tmp_path / "small.toml"
    p.write_text(text)
    return p


def tree(root):
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for d in dirs:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "dir"
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = (os.stat(p).st_ino, Path(p).read_bytes())
    return out


def existing_root(tmp_path):
    """An output root holding an earlier result of the design and a file of the user's."""
    root = tmp_path / "out"
    (root / NAME / "check").mkdir(parents=True)
    (root / NAME / "analysis.json").write_text('{"earlier": true}\n')
    (root / NAME / "check" / "report.json").write_text("{}\n")
    (root / NAME / "notes.txt").write_text("mine\n")
    (root / "other.txt").write_text("mine too\n")
    (root / ".hidden.tmp").write_text("not gearcad's\n")
    return root


def gearcad(*argv):
    return subprocess.Popen([sys.executable, "-m", "gearcad", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(proc, pattern_root, pattern, timeout=240):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        hits = list(Path(pattern_root).glob(pattern))
        if hits:
            return hits[0]
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended before {pattern} appeared: {err[-500:]}")
        time.sleep(0.02)
    proc.kill()
    pytest.fail(f"{pattern} did not appear in {timeout} s")


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_after_the_first_part_leaves_the_root_as_it_was(sig, status, small, tmp_path):
    root = existing_root(tmp_path)
    before = tree(root)
    proc = gearcad("build", small, "--out", root, "--formats", "step",
                   "--samples", "201")
    first = wait_for(proc, root, f".{NAME}.build.gearcad-*.tmp/flexspline.step")
    assert first.stat().st_size > 0          # a whole part was written before the signal
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert err.strip().splitlines()[-1] in ("gearcad: interrupted", "gearcad: terminated")
    assert "Traceback" not in err
    assert tree(root) == before


def test_sigterm_in_the_middle_of_a_run_leaves_the_root_as_it_was(small, tmp_path):
    root = existing_root(tmp_path)
    before = tree(root)
    proc = gearcad("run", small, "--out", root, "--skip-build", "--no-3d",
                   "--samples", "201")
    # the analysis is written into the design folder, the checks are running
    t0 = time.monotonic()
    while "earlier" in (root / NAME / "analysis.json").read_text():
        assert proc.poll() is None and time.monotonic() - t0 < 240
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert tree(root) == before


def test_what_a_sigkill_left_is_undone_by_the_next_run(small, tmp_path):
    root = existing_root(tmp_path)
    before = tree(root)
    proc = gearcad("build", small, "--out", root, "--formats", "step",
                   "--samples", "201")
    wait_for(proc, root, f".{NAME}.build.gearcad-*.tmp/flexspline.step")
    proc.kill()
    proc.communicate()
    left = tree(root)
    assert left != before                                  # a kill cannot clean up itself
    assert any(".gearcad-" in k for k in left)
    done = outputs.recover(root)                           # what every later run does first
    assert done and tree(root) == before


def test_two_builds_of_one_design_at_once_leave_one_complete_folder(small, tmp_path):
    root = tmp_path / "out"
    procs = [gearcad("build", small, "--out", root, "--formats", "dxf",
                     "--samples", "201") for _ in range(2)]
    results = [(p.wait(timeout=600), *p.communicate()) for p in procs]
    codes = sorted(rc for rc, _, _ in results)
    assert codes in ([0, 0], [0, 2]), results
    for rc, out, err in results:
        if rc == 2:      # the second one found the first one writing and said so
            assert "another gearcad run is writing this design" in err
            assert len(err.strip().splitlines()) == 1
    assert sorted(os.listdir(root)) == [NAME]             # no lock, no temporaries
    folder = root / NAME
    record = json.loads((folder / "design.json").read_text())
    assert sorted(os.listdir(folder)) == sorted(record["files"])
    assert sorted(record["files"]) == ["design.json", "profiles.dxf"]
    assert (folder / "profiles.dxf").read_bytes().rstrip().endswith(b"EOF")


def test_the_lock_refuses_a_second_writer_and_dies_with_its_holder(tmp_path):
    root = tmp_path / "out"
    with outputs.design_output(root, "d") as folder:
        (folder / "a.txt").write_text("a")
        code = ("import sys; from gearcad.files import outputs\n"
                "try:\n"
                "    with outputs.design_output(sys.argv[1], 'd'): pass\n"
                "except Exception as e: print(e); sys.exit(2)\n")
        r = subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 2 and "another gearcad run" in r.stdout
    assert sorted(os.listdir(root)) == ["d"] and os.listdir(root / "d") == ["a.txt"]
    r = subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert os.listdir(root / "d") == ["a.txt"]             # the files already there are kept


def test_an_error_inside_a_design_output_restores_the_folder(tmp_path):
    root = existing_root(tmp_path)
    before = tree(root)
    with pytest.raises(RuntimeError):
        with outputs.design_output(root, NAME) as folder:
            outputs.write_text(folder / "analysis.json", "half")
            outputs.write_text(folder / "new.step", "half")
            raise RuntimeError("boom")
    assert tree(root) == before
    with pytest.raises(KeyboardInterrupt):
        with outputs.design_output(root, "fresh"):
            raise KeyboardInterrupt
    assert tree(root) == before


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_cleanup_touches_only_what_gearcad_wrote(tmp_path):
    dead, live = _dead_pid(), os.getpid()
    root = tmp_path / "out"
    root.mkdir()
    stale = [f".x.step.gearcad-{dead}-0a1b2c3d.tmp", f".x.build.gearcad-{dead}-ffff0000.tmp"]
    keep = [f".x.step.gearcad-{live}-0a1b2c3d.tmp",      # a run that is still going
            f"x.gearcad-{dead}-0a1b2c3d.tmp",            # not hidden: not a gearcad name
            f".x.gearcad-{dead}-0A1B.tmp", ".x.tmp", ".x.step.12345.tmp", "notes.txt",
            f".x.gearcad-{dead}-0a1b.tmp.txt"]
    (root / stale[0]).write_text("partial")
    (root / stale[1]).mkdir()
    (root / stale[1] / "flexspline.step").write_text("partial")
    for k in keep:
        (root / k).write_text("user")
    removed = outputs.recover(root)
    assert sorted(os.listdir(root)) == sorted(keep)
    assert len(removed) == 2


def test_recover_puts_back_a_folder_a_killed_run_was_writing(tmp_path):
    dead = _dead_pid()
    root = tmp_path / "out"
    (root / "d").mkdir(parents=True)
    (root / "d" / "partial.step").write_text("half")           # what the killed run wrote
    backup = root / f".d.old.gearcad-{dead}-00000001.tmp"
    backup.mkdir()
    (backup / "analysis.json").write_text("earlier")
    journal = root / f".d.running.gearcad-{dead}-00000002.tmp"
    journal.write_text(json.dumps({"folder": "d", "backup": backup.name, "started": False}))
    (root / "e").mkdir()                                        # a killed first run of e
    (root / "e" / "half.json").write_text("{")
    (root / f".e.running.gearcad-{dead}-00000003.tmp").write_text(
        json.dumps({"folder": "e", "backup": None, "started": True}))
    # a journal that names a folder outside the root is ignored
    (root / f".f.running.gearcad-{dead}-00000004.tmp").write_text(
        json.dumps({"folder": "../victim", "backup": None, "started": True}))
    (tmp_path / "victim").mkdir()
    # design g is being written by a live run: its killed run's leftovers wait for it
    (root / "g").mkdir()
    g_backup = root / f".g.old.gearcad-{dead}-00000005.tmp"
    g_backup.mkdir()
    (g_backup / "kept.txt").write_text("g before the killed run")
    g_journal = root / f".g.running.gearcad-{dead}-00000006.tmp"
    g_journal.write_text(json.dumps({"folder": "g", "backup": g_backup.name, "started": False}))
    with outputs.design_lock(root / "g"):
        outputs.recover(root)
        assert sorted(os.listdir(root)) == sorted(["d", "g", g_backup.name, g_journal.name,
                                                   ".g.gearcad.lock"])
    assert os.listdir(root / "d") == ["analysis.json"]
    assert (tmp_path / "victim").is_dir()
    outputs.recover(root)
    assert sorted(os.listdir(root)) == ["d", "g"] and os.listdir(root / "g") == ["kept.txt"]


def test_sigterm_in_the_middle_of_a_family_leaves_the_root_as_it_was(small, tmp_path):
    fam = tmp_path / "fam.toml"
    fam.write_text(f'[family]\nname = "fam"\nbase = "{small}"\n'
                   '[[member]]\nname = "a"\n[[member]]\nname = "b"\n[[member]]\nname = "c"\n')
    root = tmp_path / "out"
    (root / "fam").mkdir(parents=True)
    (root / "fam" / "summary.csv").write_text("an earlier family\n")
    before = tree(root)
    proc = gearcad("family", fam, "--out", root, "--jobs", "1", "--skip-build", "--no-3d",
                   "--samples", "201")
    # member a is in its checks, in its scratch folder (a member folder is moved into the
    # family folder only once complete)
    wait_for(proc, root, "fam/.a.stage.gearcad-*.tmp/a/analysis.json")
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    time.sleep(0.5)                                       # no member goes on writing
    # finished members are kept for the next run (none had finished here); the member in
    # progress is put back: nothing but the member templates is new
    assert {k: v for k, v in tree(root).items() if not k.endswith(".toml")} == before
