"""Where the members of a family run: a local process pool or a Dask distributed cluster.

Every member runs ``gearcad run`` in a process of its own with a timeout, so a kernel crash
or a runaway member cannot take the batch down. Both executors take the same jobs and hand
back the same outcomes (return code, log, failure tag, time); the runner turns outcomes into
records and the manifest, so both give the same output tree.

* :class:`ProcessPool` runs ``--jobs`` members at a time on this machine, each into a
  scratch folder of its own in the output root.
* :class:`DaskCluster` submits each member as a task to a ``dask.distributed`` scheduler
  (``tcp://HOST:PORT``) or to a ``LocalCluster`` it starts on the loopback interface
  (``local:N``). A worker runs the member into a scratch folder of its own and sends the
  member's files back with the outcome; the client stages them beside the output tree. Workers
  thus need gearcad installed (the same version) but no shared file system, and the output
  tree, resume and the manifest work exactly as with the process pool. An interrupt cancels
  the member tasks; a worker stops a member whose task was cancelled. Task keys name the client
  and the output root, so clients sharing a scheduler never share a member's task.

Either way a member's new folder is complete before the runner moves it into the output tree
(its earlier folder set aside and dropped only then); a member that fails, times out or is
interrupted leaves its earlier folder as it was.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Callable, Iterable, Iterator

#: the progress lines of ``gearcad run`` that name a stage ("[2/3] solids ...", "check: ...")
_STAGE = re.compile(r"^\s*(\[\d+/\d+\]\s.*?|\w[\w ]*: .*?)\s*\.\.\.\s*$")
STAGE_TOPIC = "gearcad-family-stage"
#: member files whose text may name the folder they were written in
TEXT_SUFFIXES = (".json", ".html", ".txt", ".csv", ".log", ".svg")
_LIVE: set = set()            # member processes running now (stopped when the batch is)
_LIVE_LOCK = threading.Lock()


def stop_all(grace: float = 30.0) -> None:
    """Stop every member process still running (an interrupted batch): SIGTERM, so that each
    puts its folder back as it was, then a kill for any still running after ``grace`` s."""
    with _LIVE_LOCK:
        procs = list(_LIVE)
    for proc in procs:
        try:
            proc.terminate()
        except OSError:
            pass
    t0 = time.monotonic()
    for proc in procs:
        try:
            proc.wait(timeout=max(0.1, grace - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            kill_tree(proc)


def code_digest() -> str:
    """A digest of the gearcad source that runs the members: results of another code are not
    reused, and a worker that runs other code than the client is refused."""
    import hashlib

    import gearcad

    h = hashlib.sha256()
    root = Path(gearcad.__file__).resolve().parent
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def stage_of(line: str) -> str | None:
    """The stage a progress line of ``gearcad run`` announces, or None."""
    m = _STAGE.match(line)
    return m.group(1) if m else None


def member_command(toml_path: Path, out_root: Path, options: dict) -> list[str]:
    cmd = [sys.executable, "-m", "gearcad", "run", str(toml_path), "--out", str(out_root),
           "--principle", options["principle"], "--samples", str(options["samples"]),
           "--formats", options["formats"]]
    if options.get("angles") is not None:           # else the member template's [check] angles
        cmd += ["--angles", str(options["angles"])]
    for flag in ("no_3d", "skip_build", "skip_check", "skip_load"):
        if options.get(flag):
            cmd.append("--" + flag.replace("_", "-"))
    return cmd


#: where a member's synthesis is written in its run folder, and then in its member folder
SYNTHESIS_DIR = "synthesis"


def design_command(toml_path: Path, target: Path, name: str, synthesis: dict) -> list[str]:
    """``gearcad design`` of one member: its own gear (size, ratio and lobes of the member
    template), the family's ``[synthesis]`` settings, one process (the members run in
    parallel), the template written as ``target``."""
    cmd = [sys.executable, "-m", "gearcad", "design", "--from", str(toml_path),
           "--name", name, "--out", str(target), "--jobs", "1",
           "--objective", synthesis["objective"], "--margin", repr(float(synthesis["margin"])),
           "--max-fit", repr(float(synthesis["max_fit"])), "--seed", str(synthesis["seed"]),
           "--budget-evals", str(synthesis["budget_evals"]),
           "--budget-seconds", repr(float(synthesis["budget_seconds"]))]
    if synthesis.get("no_3d"):
        cmd.append("--no-3d")
    return cmd


def _descendants(pid: int) -> list[int]:
    """The processes below ``pid`` (Linux /proc; elsewhere none are found)."""
    children: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for e in entries:
        if e.isdigit():
            try:
                with open(f"/proc/{e}/stat", "rb") as fh:
                    ppid = int(fh.read().rsplit(b")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(e))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def kill_tree(proc: subprocess.Popen) -> None:
    """Kill a member and every process it started (a forked build worker, say)."""
    below = _descendants(proc.pid)
    for pid in [proc.pid, *below]:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    proc.wait()


def run_command(cmd: list[str], timeout: float, on_line: Callable[[str], None] | None = None,
                env: dict | None = None, should_stop: Callable[[], bool] | None = None) -> dict:
    """Run ``cmd`` with its output read line by line; stop it (kill) after ``timeout`` s.
    ``should_stop``, polled twice a second, asks the command to stop (SIGTERM, so that it
    cleans up, and a kill after a grace period): its task was cancelled. Returns ``rc``,
    ``log`` (stdout and stderr, interleaved), ``timed_out``, ``cancelled``, ``seconds``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            errors="replace", env=env, stdin=subprocess.DEVNULL)
    with _LIVE_LOCK:
        _LIVE.add(proc)
    lines: list[str] = []

    def read():
        for line in proc.stdout:
            lines.append(line)
            if on_line is not None:
                try:
                    on_line(line.rstrip("\n"))
                except Exception:  # noqa: BLE001 - a display problem must not stop the run
                    pass

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    timed_out = cancelled = False
    deadline = time.monotonic() + timeout
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                timed_out = True
                kill_tree(proc)
                break
            try:
                proc.wait(timeout=min(left, 0.5) if should_stop is not None else left)
                break
            except subprocess.TimeoutExpired:
                pass
            if should_stop is not None and _asks_to_stop(should_stop):
                cancelled = True
                _stop(proc, grace=10.0)
                break
    except BaseException:   # interrupted: the batch stops its members (stop_all)
        if proc.poll() is None:
            try:
                proc.wait(timeout=30)
            except BaseException:
                kill_tree(proc)
        raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)
    reader.join(timeout=5)
    return {"rc": proc.returncode, "log": "".join(lines), "timed_out": timed_out,
            "cancelled": cancelled, "seconds": time.perf_counter() - t0}


def _asks_to_stop(should_stop: Callable[[], bool]) -> bool:
    try:
        return bool(should_stop())
    except Exception:  # noqa: BLE001 - a failing probe does not stop a member
        return False


def _stop(proc: subprocess.Popen, grace: float) -> None:
    """SIGTERM (the member puts its folder back), a kill of its tree after ``grace`` s."""
    try:
        proc.terminate()
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        kill_tree(proc)
    except OSError:
        pass


def rewrite_paths(folder: Path, src: str, dst: str) -> None:
    """In the text files below ``folder``, the paths that name ``src`` name ``dst`` instead
    (plain and as JSON writes them): a member run in a scratch folder names its place in the
    output tree."""
    pairs = [(src.encode(), dst.encode())]
    jsrc, jdst = json.dumps(src)[1:-1].encode(), json.dumps(dst)[1:-1].encode()
    if jsrc != pairs[0][0]:
        pairs.append((jsrc, jdst))
    for f in sorted(folder.rglob("*")):
        if f.is_file() and not f.is_symlink() and f.suffix in TEXT_SUFFIXES:
            data = new = f.read_bytes()
            for a, b in pairs:
                new = new.replace(a, b)
            if new != data:
                tmp = f.with_name(f".{f.name}.part")
                tmp.write_bytes(new)
                os.replace(tmp, f)


def make_scratch(out_root: Path, name: str) -> Path:
    """A fresh scratch folder in ``out_root`` for one member run (a gearcad temporary: what a
    killed batch leaves there is removed by the next run)."""
    from gearcad.files import outputs

    return outputs.temp_dir(Path(out_root) / name, "stage")


def _run_job(job: dict, root: Path, on_line, should_stop=None) -> dict:
    """One member into ``root`` (its template written there first)."""
    toml_path = root / f"{job['name']}.toml"
    toml_path.parent.mkdir(parents=True, exist_ok=True)
    if not toml_path.is_file() or toml_path.read_text(encoding="utf-8") != job["toml"]:
        tmp = toml_path.with_suffix(".toml.part")
        tmp.write_text(job["toml"], encoding="utf-8")
        os.replace(tmp, toml_path)
    status_file = root / f".{job['name']}.status.json"
    status_file.unlink(missing_ok=True)
    env = dict(os.environ, GEARCAD_STATUS_FILE=str(status_file))
    synthesis = job["options"].get("synthesis")
    first = None
    timeout = job["timeout"]
    if synthesis:
        # the member's tooth synthesised first (into a folder of its own), then its main job
        # on the synthesised template; the synthesis moves into the member folder after
        made = root / f".{job['name']}.{SYNTHESIS_DIR}"
        shutil.rmtree(made, ignore_errors=True)
        if on_line is not None:
            on_line("synthesis: searching the tooth ...")
        first = run_command(design_command(toml_path, made / f"{job['name']}.toml",
                                           job["name"], synthesis), timeout, on_line, env,
                            should_stop)
        written = made / f"{job['name']}.toml"
        if first["rc"] not in (0, 3) or first["timed_out"] or first["cancelled"] \
                or not written.is_file():
            first["status_file"] = _status_text(status_file)
            return first
        toml_path = written
        timeout = max(1.0, timeout - first["seconds"])
    out = run_command(member_command(toml_path, root, job["options"]), timeout,
                      on_line, env, should_stop)
    out["status_file"] = _status_text(status_file)
    if first is not None:
        out["log"] = first["log"] + out["log"]
        out["seconds"] += first["seconds"]
        member_dir = root / job["name"]
        if member_dir.is_dir():
            os.replace(made, member_dir / SYNTHESIS_DIR)
            out["log"] = out["log"].replace(str(made), str(member_dir / SYNTHESIS_DIR))
    return out


def _status_text(status_file: Path) -> str | None:
    text = status_file.read_text(encoding="utf-8") if status_file.is_file() else None
    status_file.unlink(missing_ok=True)
    return text


def _staged(out: dict, scratch: Path, name: str, out_root: Path) -> dict:
    """The outcome of a run into ``scratch`` with its paths naming ``out_root``: ``stage`` is
    the member's new folder (not yet in the output tree, None if the run left none),
    ``scratch`` what the runner removes once it has taken the stage."""
    src, dst = str(scratch), str(out_root)
    stage = scratch / name
    if stage.is_dir():
        rewrite_paths(stage, src, dst)
    out["log"] = out.get("log", "").replace(src, dst)
    if out.get("status_file"):
        out["status_file"] = out["status_file"].replace(src, dst)
    out["stage"] = stage if stage.is_dir() else None
    out["scratch"] = scratch
    return out


class ProcessPool:
    """Members as local subprocesses, ``jobs`` at a time, each into a scratch folder of its
    own in the output root (the runner moves a complete member folder into place)."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.label = f"{jobs} process{'es' if jobs != 1 else ''}"

    def run(self, jobs: list[dict], out_root: Path,
            on_stage: Callable[[str, str], None]) -> Iterator[tuple[dict, dict]]:
        if not jobs:
            return
        handed: set[Path] = set()
        futures = {}
        pool = ThreadPoolExecutor(max_workers=min(self.jobs, len(jobs)))
        try:
            for job in jobs:
                def on_line(line, name=job["name"]):
                    st = stage_of(line)
                    if st:
                        on_stage(name, st)

                futures[pool.submit(self._one, job, out_root, on_line, on_stage)] = job
            for fut in as_completed(futures):
                out = fut.result()
                handed.add(out["scratch"])
                yield futures[fut], out
        except BaseException:     # an interrupt, or the runner stopped taking outcomes
            for f in futures:
                f.cancel()
            stop_all()
            raise
        finally:
            pool.shutdown(wait=True)
            for f in futures:     # outcomes never handed to the runner: their scratch
                if f.done() and not f.cancelled() and f.exception() is None \
                        and f.result()["scratch"] not in handed:
                    shutil.rmtree(f.result()["scratch"], ignore_errors=True)

    @staticmethod
    def _one(job, out_root, on_line, on_stage):
        on_stage(job["name"], "starting")
        scratch = make_scratch(out_root, job["name"])
        try:
            return _staged(_run_job(job, scratch, on_line), scratch, job["name"], out_root)
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise


# ---------------------------------------------------------------------------------------------
# Dask

def _task_cancelled(worker) -> Callable[[], bool] | None:
    """On a Dask worker, a probe that says whether the task running in this thread was
    cancelled (the client cancelled it, or went away without it): the worker then holds it as
    ``cancelled`` (or no longer holds it) while the thread still runs. None elsewhere."""
    try:
        key = worker.get_current_task()
        tasks = worker.state.tasks
    except Exception:  # noqa: BLE001 - another distributed: no cancellation probe
        return None

    def cancelled() -> bool:
        ts = tasks.get(key)
        return ts is None or ts.state in ("cancelled", "released", "forgotten")

    return cancelled


def run_member_remote(job: dict) -> dict:
    """The task a Dask worker runs: one member into a scratch folder; its files come back
    (bytes by path relative to the member folder), paths in its text files rewritten to the
    client's output root. A member whose task is cancelled is stopped (SIGTERM, then a kill)
    and its scratch folder removed; a worker never writes into the client's output root."""
    try:  # the worker, taken in the task's thread: the output reader runs in another
        from distributed import get_worker

        worker = get_worker()
    except Exception:  # noqa: BLE001 - outside a worker: no progress events
        worker = None

    def publish(stage):
        if worker is not None:
            try:
                worker.log_event(STAGE_TOPIC, {"member": job["name"], "stage": stage})
            except Exception:  # noqa: BLE001 - progress is a nicety
                pass

    def on_line(line):
        st = stage_of(line)
        if st:
            publish(st)

    digest = code_digest()
    if job.get("code") and digest != job["code"]:
        return {"rc": None, "timed_out": False, "seconds": 0.0, "status_file": None,
                "files": {}, "log": "this worker runs another gearcad than the client "
                                    f"(code {digest[:12]} vs {job['code'][:12]}): install "
                                    "the same gearcad on the workers\n"}
    should_stop = _task_cancelled(worker) if worker is not None else None
    scratch = Path(tempfile.mkdtemp(prefix="gearcad-member-"))
    try:
        publish("starting")
        out = _staged(_run_job(job, scratch, on_line, should_stop), scratch, job["name"],
                      Path(job["out_root"]))
        stage = out.pop("stage")
        out.pop("scratch")
        files: dict[str, bytes] = {}
        if stage is not None and not out.get("cancelled"):
            for f in sorted(stage.rglob("*")):
                if f.is_file():
                    files[f.relative_to(stage).as_posix()] = f.read_bytes()
        out["files"] = files
        return out
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def stage_member_files(files: dict[str, bytes], stage: Path) -> None:
    """Files sent back by a worker, written as the folder ``stage`` (the runner moves it into
    the output tree once the member is known complete)."""
    root = Path(stage).resolve()
    root.mkdir()
    for rel in sorted(files):
        target = (root / rel).resolve()
        if root not in target.parents:
            raise ValueError(f"a worker sent a file outside the member folder: {rel}")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(files[rel])


def task_key(job: dict, client_id: str) -> str:
    """The Dask key of a member's task: the member, its input hash, and the client and output
    root it is run for, so that two clients (or two output roots) never share a task and its
    paths."""
    import hashlib

    whose = hashlib.sha256(f"{client_id}\0{job['out_root']}".encode()).hexdigest()[:12]
    return f"gearcad-member-{job['name']}-{job['hash'][:12]}-{whose}"


class DaskCluster:
    """Members as tasks on a ``dask.distributed`` cluster: ``tcp://HOST:PORT`` of a running
    scheduler, or ``local:N`` for a LocalCluster of N single-threaded worker processes on the
    loopback interface (started and stopped here)."""

    def __init__(self, scheduler: str):
        self.scheduler = scheduler
        if scheduler.startswith("local:"):
            n = scheduler.split(":", 1)[1]
            if not n.isdigit() or int(n) < 1:
                raise ValueError(f"--scheduler {scheduler}: local:N needs N >= 1 workers")
            self.local_workers = int(n)
            self.label = f"Dask LocalCluster, {n} workers"
        elif re.fullmatch(r"(tcp|tls)://[^\s:/]+:\d+", scheduler):
            self.local_workers = 0
            self.label = f"Dask scheduler {scheduler}"
        else:
            raise ValueError(f"--scheduler {scheduler!r}: use tcp://HOST:PORT or local:N")

    def _client(self):
        import logging

        from distributed import Client, LocalCluster

        if self.local_workers:
            cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.ERROR)
            return Client(cluster), cluster
        try:
            return Client(self.scheduler, timeout="20s"), None
        except OSError as exc:
            raise ValueError(f"--scheduler {self.scheduler}: no scheduler answers ({exc})") \
                from None

    def run(self, jobs: list[dict], out_root: Path,
            on_stage: Callable[[str, str], None]) -> Iterable[tuple[dict, dict]]:
        """The members as tasks; an interrupt (or the runner no longer taking outcomes)
        cancels every task not yet handed back, and the workers stop the members they run
        (:func:`run_member_remote`)."""
        if not jobs:
            return
        from distributed import as_completed as dask_completed

        client, cluster = self._client()
        futures = {}
        try:
            def handler(event):
                msg = event[1] if isinstance(event, tuple) else event
                if isinstance(msg, dict) and "member" in msg:
                    on_stage(msg["member"], msg.get("stage", ""))

            try:
                client.subscribe_topic(STAGE_TOPIC, handler)
            except Exception:  # noqa: BLE001 - progress is a nicety
                pass
            for job in jobs:
                fut = client.submit(run_member_remote, job, pure=False,
                                    key=task_key(job, client.id))
                futures[fut] = job
            for fut in dask_completed(list(futures)):
                job = futures.pop(fut)
                try:
                    out = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker, a broken task
                    out = {"rc": None, "log": f"{type(exc).__name__}: {exc}\n",
                           "timed_out": False, "seconds": 0.0, "status_file": None,
                           "files": {}}
                fut.release()            # the member's files leave the worker's memory
                files = out.pop("files", {})
                out["scratch"] = make_scratch(out_root, job["name"])
                out["stage"] = None
                if files:
                    try:
                        stage_member_files(files, out["scratch"] / job["name"])
                    except BaseException:
                        shutil.rmtree(out["scratch"], ignore_errors=True)
                        raise
                    out["stage"] = out["scratch"] / job["name"]
                yield job, out
        except BaseException:
            if futures:
                try:
                    client.cancel(list(futures), force=True)
                except Exception:  # noqa: BLE001 - the scheduler is gone: nothing runs
                    pass
            raise
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
