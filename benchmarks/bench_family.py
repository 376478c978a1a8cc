"""Family throughput: members per minute with 1 and 2 local workers and through a 2-worker Dask
LocalCluster, in one run; then a resume demonstration (a batch killed part way and run again).

    python benchmarks/bench_family.py [--members 8] [--angles 31] [--samples 401] [--build]

The family is a sweep of the reference design (ratios x kappa). Members run light by default
(no solids, no 3D check) so that the figure measures the batch machinery and the parallelism,
not one member's solids; ``--build`` adds the solids. The load average of the machine is
printed with the figures: other work on the same cores lowers the speed-up. The CPU time of
each run (all its processes) per member shows what the batch machinery itself costs,
whatever the load.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"
RECORD = "family-member.json"


def family_file(folder: Path, members: int) -> Path:
    ratios = [50, 60, 80, 100, 120, 160, 70, 90, 110, 130, 140, 150]
    kappas = [1.0, 1.05]
    n_r = max(1, (members + 1) // 2)
    if n_r > len(ratios):
        raise SystemExit(f"--members {members}: at most {2 * len(ratios)}")
    p = folder / "bench-family.toml"
    p.write_text(f'[family]\nname = "bench"\nbase = "{REFERENCE.as_posix()}"\n'
                 f'[sweep]\nname = "i{{ratio}}-k{{kappa}}"\nratio = {ratios[:n_r]}\n'
                 f'"wave_generator.kappa" = {kappas[:1] if members == 1 else kappas}\n')
    return p


def command(fam: Path, out: Path, light: list[str], *extra) -> list[str]:
    return [sys.executable, "-m", "gearcad", "family", str(fam), "--out", str(out), *light,
            *extra]


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed(cmd: list[str]) -> tuple[float, str]:
    """Wall time of ``cmd`` (the CPU time of it and all its processes in ``timed.cpu``)."""
    t0, c0 = time.perf_counter(), _child_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    timed.cpu = _child_cpu() - c0
    if r.returncode not in (0, 1, 3):
        raise SystemExit(f"family run failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return dt, r.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--members", type=int, default=8)
    ap.add_argument("--angles", type=int, default=31)
    ap.add_argument("--samples", type=int, default=401)
    ap.add_argument("--build", action="store_true", help="build the solids too")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster run")
    args = ap.parse_args(argv)
    light = ["--no-3d", "--angles", str(args.angles), "--samples", str(args.samples)]
    if not args.build:
        light.append("--skip-build")
    tmp = Path(tempfile.mkdtemp(prefix="bench-family-"))
    try:
        fam = family_file(tmp, args.members)
        runs = [("1 process", ["--jobs", "1"]), ("2 processes", ["--jobs", "2"])]
        try:
            import distributed  # noqa: F401

            if not args.no_dask:
                runs.append(("Dask LocalCluster, 2 workers", ["--scheduler", "local:2"]))
        except ImportError:
            print("(dask.distributed not installed: no LocalCluster run)")
        print("family: a sweep of the reference (ratio x kappa); member options: "
              + " ".join(light))
        print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        results = []
        for label, extra in runs:
            out = tmp / label.replace(" ", "_").replace(",", "")
            dt, stdout = timed(command(fam, out, light, *extra))
            rows = json.loads((out / "bench" / "manifest.json").read_text())["members"]
            bad = [r for r in rows if r["status"] not in ("OK", "WARNINGS", "INTERFERENCE")]
            if bad:
                raise SystemExit(f"{label}: {bad[0]['name']} {bad[0]['status']}: "
                                 f"{bad[0]['message']}")
            members = len(rows)
            member_s = sum(r["wall_time_s"] for r in rows) / members
            results.append((label, members, dt, timed.cpu))
            print(f"  {label:30s} {members} members in {dt:6.1f} s: "
                  f"{members / dt * 60:6.1f} members/min (one member {member_s:.1f} s, "
                  f"CPU {timed.cpu / members:.1f} s per member)", flush=True)
        base = results[0][2]
        print("\n| executor | members | wall time (s) | members/min | speed-up | "
              "CPU s per member |")
        print("|---|---:|---:|---:|---:|---:|")
        for label, members, dt, cpu in results:
            print(f"| {label} | {members} | {dt:.1f} | {members / dt * 60:.1f} | "
                  f"{base / dt:.2f} | {cpu / members:.2f} |")
        print(f"load average after: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

        # resume: kill a 2-process batch after half of its members, run it again
        out = tmp / "resume"
        root = out / "bench"
        full = results[1][2]
        members = results[1][1]
        proc = subprocess.Popen(command(fam, out, light, "--jobs", "2"),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        t0 = time.perf_counter()
        while len(list(root.glob(f"*/{RECORD}"))) < members // 2 and proc.poll() is None:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        killed_after = time.perf_counter() - t0
        kept = len(list(root.glob(f"*/{RECORD}")))
        dt, stdout = timed(command(fam, out, light, "--jobs", "2"))
        line = next(ln for ln in stdout.splitlines() if " to run, " in ln)
        print(f"\nresume: killed after {killed_after:.1f} s with {kept} of {members} members "
              f"finished; the next run: {line.split(': ', 1)[1].split(' (')[0]}, "
              f"{dt:.1f} s instead of {full:.1f} s for the whole family "
              f"({full - dt:.1f} s saved)")
        dt2, _ = timed(command(fam, out, light, "--jobs", "2"))
        print(f"resume: a third run with nothing changed: {dt2:.1f} s (every member reused)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
