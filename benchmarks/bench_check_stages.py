"""Benchmark: the 2D check stages of the main job on the reference design, the plain path
against the shared one, in the same process.

What ``gearcad run`` / ``gearcad check`` runs in the main process without the mesh check of
the built parts (``--no-3d``: ``run_3d=False``), with the loaded behaviour on (the main job
turns it on): :func:`gearcad.checks.pipeline.prepare` (the automatic axial law of
``axial = "auto"``), :func:`~gearcad.checks.pipeline.run_stages` (2D sweep, backlash,
trajectories, coning sections, loaded behaviour) and
:func:`~gearcad.checks.pipeline.report_dict` (the axial table). Each repeat runs the plain
path (:func:`gearcad.checks.clearance.plain_path`: every stage computes its own poses) and
the shared one (the default), in alternating order, each from cold caches (the resolved law
and the sweeps kept for sharing are forgotten first); the CPU time (``time.process_time``)
of each stage is printed as the median over the repeats, and the two reports are compared
(they must be equal).

    python benchmarks/bench_check_stages.py [--repeats 5] [--template PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace
from pathlib import Path

TEMPLATE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-reference.toml"


def _forget():
    from gearcad.checks import axial, clearance

    axial._RESOLVED.clear()
    axial._HOW.clear()
    clearance.clear_shared()


def run_once(design, analysis, settings, plain: bool) -> tuple[dict, dict]:
    """One check without the mesh check of the built parts: CPU seconds per stage and the
    report (as JSON text, for the comparison)."""
    from contextlib import nullcontext

    from gearcad.checks import pipeline
    from gearcad.checks.clearance import plain_path

    _forget()
    cpu: dict = {}
    with plain_path() if plain else nullcontext():
        t = time.process_time()
        ctx = pipeline.prepare(design, settings, analysis, progress=None)
        cpu["prepare (axial law)"] = time.process_time() - t
        for name, stage in pipeline.STAGES:
            t = time.process_time()
            ctx.results[name] = stage(ctx)
            cpu[name] = time.process_time() - t
        t = time.process_time()
        report = pipeline.report_dict(ctx)
        cpu["report_dict (axial table)"] = time.process_time() - t
    cpu.pop("parts", None)
    cpu["total"] = sum(cpu.values())
    return cpu, report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--template", type=Path, default=TEMPLATE)
    args = ap.parse_args(argv)

    from gearcad.checks.settings import resolve_settings
    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design

    design = load_design(args.template)
    analysis = analyze(design, "exact", "envelope", 1001)
    settings = replace(resolve_settings(design, "exact", False, 1001, None), loaded=True)
    run_once(design, analysis, settings, plain=False)         # warm-up: imports, numba
    times: dict = {"plain": [], "shared": []}
    same = True
    for k in range(args.repeats):
        order = ("plain", "shared") if k % 2 == 0 else ("shared", "plain")
        got = {}
        for way in order:
            cpu, rep = run_once(design, analysis, settings, plain=way == "plain")
            times[way].append(cpu)
            got[way] = json.dumps(rep, sort_keys=True, default=str)
        same &= got["plain"] == got["shared"]
    stages = list(times["plain"][0])
    print(f"{design.name}: CPU seconds per stage, median of {args.repeats} interleaved runs "
          f"each way (time.process_time)")
    print(f"  {'stage':28s} {'plain':>8s} {'shared':>8s} {'ratio':>7s}")
    for s in stages:
        p = statistics.median(t[s] for t in times["plain"])
        q = statistics.median(t[s] for t in times["shared"])
        print(f"  {s:28s} {p:8.3f} {q:8.3f} {p / q if q > 0 else float('nan'):7.2f}")
    print("  reports equal:", same)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
