"""Where the members of a family run: a local process pool or a Dask distributed cluster.

Every member runs ``gearcad run`` in a process of its own with a timeout, so a kernel crash
or a runaway member cannot take the batch down. Both executors take the same jobs and hand
back the same outcomes (return code, log, failure tag, time); the runner turns outcomes into
records and the manifest, so both give the same output tree.

* :class:`ProcessPool` runs ``--jobs`` members at a time on this machine, each writing
  straight into the output tree.
* :class:`DaskCluster` submits each member as a task to a ``dask.distributed`` scheduler
  (``tcp://HOST:PORT``) or to a ``LocalCluster`` it starts on the loopback interface
  (``local:N``). A worker runs the member into a scratch folder of its own and sends the
  member's files back with the outcome; the client writes them into the output tree. Workers
  thus need gearcad installed (the same version) but no shared file system, and the output
  tree, resume and the manifest work exactly as with the process pool.
"""

from __future__ import annotations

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
           "--formats", options["formats"], "--angles", str(options["angles"])]
    for flag in ("no_3d", "skip_build", "skip_check"):
        if options.get(flag):
            cmd.append("--" + flag.replace("_", "-"))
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
                env: dict | None = None) -> dict:
    """Run ``cmd`` with its output read line by line; stop it (kill) after ``timeout`` s.
    Returns ``rc``, ``log`` (stdout and stderr, interleaved), ``timed_out``, ``seconds``."""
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
    timed_out = False
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        kill_tree(proc)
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
            "seconds": time.perf_counter() - t0}


def _run_job(job: dict, out_root: Path, on_line) -> dict:
    """One member into ``out_root`` (its template written there first)."""
    toml_path = out_root / f"{job['name']}.toml"
    toml_path.parent.mkdir(parents=True, exist_ok=True)
    if not toml_path.is_file() or toml_path.read_text(encoding="utf-8") != job["toml"]:
        tmp = toml_path.with_suffix(".toml.part")
        tmp.write_text(job["toml"], encoding="utf-8")
        os.replace(tmp, toml_path)
    status_file = out_root / f".{job['name']}.status.json"
    status_file.unlink(missing_ok=True)
    env = dict(os.environ, GEARCAD_STATUS_FILE=str(status_file))
    out = run_command(member_command(toml_path, out_root, job["options"]), job["timeout"],
                      on_line, env)
    out["status_file"] = status_file.read_text(encoding="utf-8") \
        if status_file.is_file() else None
    status_file.unlink(missing_ok=True)
    return out


class ProcessPool:
    """Members as local subprocesses, ``jobs`` at a time."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.label = f"{jobs} process{'es' if jobs != 1 else ''}"

    def run(self, jobs: list[dict], out_root: Path,
            on_stage: Callable[[str, str], None]) -> Iterator[tuple[dict, dict]]:
        if not jobs:
            return
        with ThreadPoolExecutor(max_workers=min(self.jobs, len(jobs))) as pool:
            futures = {}
            for job in jobs:
                def on_line(line, name=job["name"]):
                    st = stage_of(line)
                    if st:
                        on_stage(name, st)

                futures[pool.submit(self._one, job, out_root, on_line, on_stage)] = job
            try:
                for fut in as_completed(futures):
                    yield futures[fut], fut.result()
            except BaseException:
                for f in futures:
                    f.cancel()
                stop_all()
                raise

    @staticmethod
    def _one(job, out_root, on_line, on_stage):
        on_stage(job["name"], "starting")
        return _run_job(job, out_root, on_line)


# ---------------------------------------------------------------------------------------------
# Dask

def run_member_remote(job: dict) -> dict:
    """The task a Dask worker runs: one member into a scratch folder; its files come back
    (bytes by path relative to the member folder), paths in its text files rewritten to the
    client's output root."""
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
    scratch = Path(tempfile.mkdtemp(prefix="gearcad-member-"))
    try:
        publish("starting")
        out = _run_job(job, scratch, on_line)
        src, dst = str(scratch), job["out_root"]
        files: dict[str, bytes] = {}
        member_dir = scratch / job["name"]
        if member_dir.is_dir():
            for f in sorted(member_dir.rglob("*")):
                if f.is_file():
                    data = f.read_bytes()
                    if f.suffix in (".json", ".html", ".txt", ".csv", ".log"):
                        data = data.replace(src.encode(), dst.encode())
                    files[f.relative_to(member_dir).as_posix()] = data
        out["files"] = files
        out["log"] = out["log"].replace(src, dst)
        if out.get("status_file"):
            out["status_file"] = out["status_file"].replace(src, dst)
        return out
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def write_member_files(files: dict[str, bytes], out_root: Path, name: str) -> None:
    """Files sent back by a worker, as the member folder ``out_root/name``: written whole or
    not at all, like the folder of a local run."""
    if not files:
        return
    from gearcad.files import outputs

    with outputs.design_output(out_root, name, keep_existing=False) as member_dir:
        root = Path(member_dir).resolve()
        for rel in sorted(files):
            target = (root / rel).resolve()
            if root not in target.parents:
                raise ValueError(f"a worker sent a file outside the member folder: {rel}")
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.part")
            tmp.write_bytes(files[rel])
            os.replace(tmp, target)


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
        if not jobs:
            return
        from distributed import as_completed as dask_completed

        client, cluster = self._client()
        try:
            def handler(event):
                msg = event[1] if isinstance(event, tuple) else event
                if isinstance(msg, dict) and "member" in msg:
                    on_stage(msg["member"], msg.get("stage", ""))

            try:
                client.subscribe_topic(STAGE_TOPIC, handler)
            except Exception:  # noqa: BLE001 - progress is a nicety
                pass
            futures = {}
            for job in jobs:
                fut = client.submit(run_member_remote, job, pure=False,
                                    key=f"gearcad-member-{job['name']}-{job['hash'][:12]}")
                futures[fut] = job
            pending = dask_completed(list(futures))
            for fut in pending:
                job = futures.pop(fut)
                try:
                    out = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker, a broken task
                    out = {"rc": None, "log": f"{type(exc).__name__}: {exc}\n",
                           "timed_out": False, "seconds": 0.0, "status_file": None,
                           "files": {}}
                fut.release()            # the member's files leave the worker's memory
                write_member_files(out.pop("files", {}), out_root, job["name"])
                yield job, out
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
