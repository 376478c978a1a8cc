"""Stability over the design space: seeded in-domain designs, each through the conjugate
analysis and the 2D meshing check in a subprocess with a timeout, tagged

    OK             the set meshes (2D sweep within the penetration tolerance)
    INTERFERENCE   it interferes beyond the tolerance (confirmed by the brute force:
                   tests/brute_force.py at the worst tooth position)
    INVALID_INPUT  the template validation refused it (DesignError)
    SOLVE_FAILED   the conjugate solve or the CS flank failed (SolveError)
    NOT_SOLID      a solid failed (BuildError; only with --solids)
    TIMEOUT        the subprocess ran past --timeout
    CRASH          any other exception

The designs come from tests/designs.py (sizes 14 to 40, ratios 30 to 160, two and three lobes,
both models, kappa 0.9 to 1.3, tooth perturbed but G1, z1 up to 320).

    python benchmarks/stability.py --designs 200 --seed 1 [--jobs 2] [--timeout 300]
"""

from __future__ import annotations

import argparse
import collections
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))          # this source tree's gearcad, wherever it runs from
TAGS = ("OK", "INTERFERENCE", "INVALID_INPUT", "SOLVE_FAILED", "NOT_SOLID", "TIMEOUT", "CRASH")


def child(seed: int, index: int, angles: int, solids: bool) -> dict:
    """One design: analysis, the 2D check stages (sweep, backlash, trajectories), the brute
    force at the worst position when it interferes."""
    sys.path.insert(0, str(ROOT / "tests"))
    import math

    import numpy as np

    from designs import random_designs
    from gearcad.checks import pipeline
    from gearcad.checks.settings import resolve_settings
    from gearcad.core.analysis import analyze
    from gearcad.core.errors import BuildError, DesignError, SolveError

    out = {"seed": seed, "index": index}
    try:
        d = random_designs(index + 1, seed)[index]
        out.update(name=d.name, z1=d.z1, z2=d.z2, lobes=d.lobes, model=d.model,
                   module=d.module, kappa=round(2 * d.w0 / (d.module * (d.z2 - d.z1)), 4))
        a = analyze(d, "exact", "envelope", 1001)
        s = resolve_settings(d, "exact", False, 1001, False, angles=angles)
        ctx = pipeline.prepare(d, s, a, progress=None)
        for name, stage in pipeline.STAGES:
            if name in ("sweep_2d", "backlash", "trajectories"):
                ctx.results[name] = stage(ctx)
        ctx.results["coning"] = []
        summ = pipeline.summary_section(ctx)
        out.update(verdict=summ["verdict"], min_clearance=summ["min_clearance"],
                   tolerance=summ["penetration_tolerance"], worst=summ["worst"],
                   warnings=list(a.cs.warnings))
        out["tag"] = "OK" if summ["verdict"] == "meshes" else "INTERFERENCE"
        if out["tag"] == "INTERFERENCE":
            from brute_force import side_clearances

            phi = summ["worst"]["phi"]
            r, l_ = side_clearances(ctx.kinematics, a.profile, a.cs, phi)
            b = r if summ["worst"]["flank"] == "right" else l_
            out["brute_force"] = b
            out["confirmed"] = bool(b < -summ["penetration_tolerance"]
                                    and abs(b - summ["min_clearance"])
                                    <= max(3e-4, 0.02 * abs(b)))
        if solids:
            from gearcad.solids.build import build_all
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                build_all(d, a, Path(tmp), formats=("stl",), progress=None)
        del math, np
    except DesignError as exc:
        out.update(tag="INVALID_INPUT", message=str(exc))
    except SolveError as exc:
        out.update(tag="SOLVE_FAILED", message=str(exc))
    except BuildError as exc:
        out.update(tag="NOT_SOLID", message=str(exc))
    except Exception as exc:  # noqa: BLE001 - the point of the run is to see them
        out.update(tag="CRASH", message=f"{type(exc).__name__}: {exc}")
    return out


def run_one(seed: int, index: int, args) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(seed), str(index),
           "--angles", str(args.angles)] + (["--solids", "1"] if index < args.solids else [])
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout,
                           cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"seed": seed, "index": index, "tag": "TIMEOUT",
                "seconds": round(time.perf_counter() - t0, 1)}
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        return {"seed": seed, "index": index, "tag": "CRASH",
                "message": (p.stderr.strip().splitlines() or ["no output"])[-1],
                "seconds": round(time.perf_counter() - t0, 1)}
    res = json.loads(lines[-1])
    res["seconds"] = round(time.perf_counter() - t0, 1)
    return res


def table(results: list[dict]) -> str:
    count = collections.Counter(r["tag"] for r in results)
    rows = ["| tag | designs |", "|---|---|"]
    rows += [f"| {t} | {count.get(t, 0)} |" for t in TAGS]
    inter = [r for r in results if r["tag"] == "INTERFERENCE"]
    if inter:
        conf = sum(1 for r in inter if r.get("confirmed"))
        rows.append(f"\nINTERFERENCE confirmed by the brute force: {conf} of {len(inter)}")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per design")
    ap.add_argument("--angles", type=int, default=91, help="WG angles of the 2D sweep")
    ap.add_argument("--solids", type=int, default=0, metavar="K",
                    help="build the solids (STL) of the first K designs too")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every result here")
    ap.add_argument("--child", nargs=2, type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        print(json.dumps(child(args.child[0], args.child[1], args.angles, args.solids > 0)))
        return 0
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as ex:
        futs = [ex.submit(run_one, args.seed, i, args) for i in range(args.designs)]
        results = []
        for f in futs:
            r = f.result()
            results.append(r)
            extra = ""
            if r["tag"] in ("OK", "INTERFERENCE"):
                extra = (f" min clearance {r['min_clearance'] * 1e3:8.3f} um"
                         + (f", brute force {r['brute_force'] * 1e3:8.3f} um"
                            f" ({'confirmed' if r['confirmed'] else 'NOT confirmed'})"
                            if r["tag"] == "INTERFERENCE" else ""))
            else:
                extra = " " + r.get("message", "")
            print(f"{r['index']:4d} {r.get('name', '?'):10s} z1={r.get('z1', '?')!s:>4} "
                  f"lobes={r.get('lobes', '?')} {r.get('model', '?'):7s} "
                  f"kappa={r.get('kappa', '?')!s:6s} {r['tag']:13s}{extra} "
                  f"[{r.get('seconds', 0):.1f} s]", flush=True)
    print(f"\n{len(results)} designs, seed {args.seed}, {time.perf_counter() - t0:.0f} s\n")
    print(table(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    bad = sum(1 for r in results if r["tag"] in ("CRASH", "TIMEOUT"))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
