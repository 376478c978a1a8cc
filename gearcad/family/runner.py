"""``gearcad family FAMILY.toml``: a whole gear family, members in parallel.

Every member runs the main job (``gearcad run``) in a process of its own, with a timeout, so a
kernel crash or a runaway member cannot take the batch down; failures are tagged
(``INVALID_INPUT``, ``SOLVE_FAILED``, ``NOT_SOLID``, ``TIMEOUT``, ``CRASH``) with their one-line message. Output:

    out/<family>/<member>.toml        the expanded member template (re-runnable on its own)
    out/<family>/<member>/...         that member's analysis, solids and report
    out/<family>/<member>.log         what the member printed
    out/<family>/family.json, summary.csv, family.png
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import tomli_w

from gearcad.core import outputs as atomic
from gearcad.pictures.figures import save_figure
from gearcad.family.members import load_family, member_summary_row


def _member_command(toml_path: Path, out_root: Path, args) -> list[str]:
    cmd = [sys.executable, "-m", "gearcad", "run", str(toml_path), "--out", str(out_root),
           "--principle", args.principle, "--samples", str(args.samples), "--formats",
           args.formats, "--angles", str(args.angles)]
    for flag in ("no_3d", "skip_build", "skip_check"):
        if getattr(args, flag):
            cmd.append("--" + flag.replace("_", "-"))
    return cmd


def _tag(rc: int, status_file: Path) -> str:
    if rc == 0:
        return "OK"
    if rc == 2 and status_file.is_file():
        return json.loads(status_file.read_text()).get("status", "FAILED")
    return "CRASH"


_CHILDREN: set[subprocess.Popen] = set()
_CHILDREN_LOCK = threading.Lock()


def _run_child(cmd: list[str], timeout: float, env: dict) -> subprocess.CompletedProcess:
    """``subprocess.run`` that :func:`stop_members` can reach."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    with _CHILDREN_LOCK:
        _CHILDREN.add(proc)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise subprocess.TimeoutExpired(cmd, timeout, output=out, stderr=err) from None
    finally:
        with _CHILDREN_LOCK:
            _CHILDREN.discard(proc)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def stop_members(grace: float = 30.0) -> None:
    """SIGTERM to every member still running (each puts its folder back), then wait."""
    with _CHILDREN_LOCK:
        running = list(_CHILDREN)
    for proc in running:
        proc.terminate()
    t0 = time.monotonic()
    for proc in running:
        try:
            proc.wait(timeout=max(0.1, grace - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            proc.kill()


def run_member(member, out_root: Path, args) -> dict:
    toml_path = out_root / f"{member.name}.toml"
    atomic.write_text(toml_path, "# expanded gear-family member, written by gearcad family\n"
                      + tomli_w.dumps(member.raw))
    t0 = time.perf_counter()
    log_path = out_root / f"{member.name}.log"
    status_file = out_root / f".{member.name}.status.json"
    status_file.unlink(missing_ok=True)
    env = dict(os.environ, GEARCAD_STATUS_FILE=str(status_file))
    try:
        proc = _run_child(_member_command(toml_path, out_root, args), args.timeout, env)
        status = _tag(proc.returncode, status_file)
        status_file.unlink(missing_ok=True)
        log = proc.stdout + proc.stderr
        message = proc.stderr.strip().splitlines()[-1] if proc.returncode else ""
    except subprocess.TimeoutExpired as exc:
        status = "TIMEOUT"
        log = (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) \
            else (exc.stdout or "")
        message = f"no result within {args.timeout:.0f} s"
    atomic.write_text(log_path, log)
    result = {"name": member.name, "status": status, "message": message,
              "seconds": round(time.perf_counter() - t0, 2)}
    res_file = out_root / member.name / "result.json"
    if status == "OK" and res_file.is_file():
        result.update({k: v for k, v in json.loads(res_file.read_text()).items()
                       if k not in ("name", "status", "message", "seconds")})
    return result


def plot_family(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "OK" and r["concave_radius"] is not None]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    names = [r["name"] for r in ok]
    x = range(len(ok))
    ax1.bar([i - 0.2 for i in x], [r["concave_radius"] for r in ok], 0.4, label="concave")
    ax1.bar([i + 0.2 for i in x], [r["convex_radius"] or 0 for r in ok], 0.4, label="convex")
    ax1.set_xticks(list(x), names, rotation=30, ha="right", fontsize=8)
    ax1.set_ylabel("fitted CS arc radius (mm)")
    ax1.legend()
    ax1.set_title("CS flank arcs per member")
    ax2.bar([i - 0.2 for i in x], [r["concave_max_dev_um"] for r in ok], 0.4, label="concave")
    ax2.bar([i + 0.2 for i in x], [r["convex_max_dev_um"] or 0 for r in ok], 0.4,
            label="convex")
    ax2.set_xticks(list(x), names, rotation=30, ha="right", fontsize=8)
    ax2.set_ylabel("max deviation of the fit (um)")
    ax2.legend()
    ax2.set_title("fit quality per member")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def run_family(args) -> int:
    """Run every member of the family file ``args.family``; ``args`` carries the CLI options."""
    fam = load_family(args.family)
    if args.jobs < 1:
        raise ValueError("--jobs must be >= 1")
    out_root = Path(args.out) / fam.name
    out_root.mkdir(parents=True, exist_ok=True)
    n = len(fam.members)
    print(f"family {fam.name}: {n} members, {min(args.jobs, n)} at a time", flush=True)
    t0 = time.perf_counter()
    results = {}
    with ThreadPoolExecutor(max_workers=min(args.jobs, n)) as pool:
        futures = {pool.submit(run_member, m, out_root, args): m.name for m in fam.members}
        try:
            for k, fut in enumerate(as_completed(futures), 1):
                r = fut.result()
                results[r["name"]] = r
                extra = f": {r['message']}" if r["message"] else ""
                print(f"  [{k}/{n}] {r['name']}: {r['status']} in {r['seconds']:.1f} s{extra}",
                      flush=True)
        except BaseException:   # interrupted: start no more members, stop the running ones
            for fut in futures:
                fut.cancel()
            stop_members()
            raise
    ordered = [results[m.name] for m in fam.members]
    rows = [member_summary_row(r) for r in ordered]
    atomic.write_json(out_root / "family.json", {"family": fam.name, "source": fam.source,
                                                 "members": ordered})
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic.write_text(out_root / "summary.csv", buf.getvalue())
    plot_family(rows, out_root / "family.png")
    failed = [r for r in ordered if r["status"] != "OK"]
    print(f"done in {time.perf_counter() - t0:.1f} s: {n - len(failed)} of {n} OK -> {out_root}")
    return 1 if failed else 0
