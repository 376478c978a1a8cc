"""Benchmark of the main job (``gearcad run``) on the reference design.

    python benchmarks/bench_run.py [--repeat 3] [--before CHECKOUT] [--quick] [--json FILE]
                                   [--template PATH]

1. Stages of the main job, in this process: the analysis, each solid, STEP, STL, DXF, the 2D
   sweep, coning sections, the 3D check and the report; where the earlier path still exists it
   runs beside the current one (caps as one face vs in sectors, STEP with vs without p-curves,
   the 3D check against the whole ring vs the ring piece of each space) and the ratio is shown.
2. STEP files: size, entity counts, write time and read-back time (OCCT's STEPControl_Reader,
   build123d's ``import_step`` and, when installed, gmsh's OpenCASCADE importer as an
   independent reader), and the volumes read back against the built ones.
3. Whole processes, interleaved and repeated (median of ``--repeat``): ``gearcad run``,
   ``gearcad build --formats step`` and the py_gearworks baseline (``SpurGear(160)`` and
   ``SpurRingGear(162)`` at the same module and face width, both written to STEP); with
   ``--before``, ``gearcad run`` of another checkout (an earlier version) as well.
4. A cold analysis: the first analysis in a fresh process (roots, contact test and fits), and
   the import time apart.

Every timing is a median, and every comparison a ratio within this one run (the machine's
speed drifts). py_gearworks and gmsh are benchmark-only dependencies (``gearcad[bench]``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"

PY_GEARWORKS = """
import sys, build123d as bd, py_gearworks as pg
m, b, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
gear = pg.SpurGear(number_of_teeth=160, module=m, height=b).build_part()
ring = pg.SpurRingGear(number_of_teeth=162, module=m, height=b).build_part()
bd.export_step(gear, out + "/spur_gear.step")
bd.export_step(ring, out + "/ring_gear.step")
"""

COLD = """
import json, sys, time
t0 = time.perf_counter()
from gearcad.core.analysis import analyze
from gearcad.files.templates import load_design
t1 = time.perf_counter()
d = load_design(sys.argv[1])
t2 = time.perf_counter()
a = analyze(d)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "load_s": t2 - t1, "analysis_s": t3 - t2,
                  "parts_s": a.timings}))
"""


def median_time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def run_process(cmd, env=None, cwd=None) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process and its children, user + system)."""
    import resource

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode not in (0, 3):             # 3: done, the set interferes
        raise SystemExit(f"{' '.join(map(str, cmd))}: exit {p.returncode}\n{p.stderr[-2000:]}")
    return dt, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def tree_env(tree: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)
    env.setdefault("MPLBACKEND", "Agg")
    return env


def step_entities(path: Path) -> Counter:
    text = path.read_text(errors="ignore")
    return Counter(re.findall(r"^#\d+\s*=\s*([A-Z_0-9]+)\s*\(", text, re.M))


def read_ocp(path: Path) -> float:
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader

    t = time.perf_counter()
    r = STEPControl_Reader()
    if r.ReadFile(str(path)) != IFSelect_RetDone:
        raise SystemExit(f"{path}: STEPControl_Reader cannot read it")
    r.TransferRoots()
    return time.perf_counter() - t


def read_build123d(path: Path) -> tuple[float, float, bool]:
    from build123d import import_step

    t = time.perf_counter()
    shape = import_step(str(path))
    dt = time.perf_counter() - t
    return dt, shape.volume, all(s.is_valid for s in shape.solids())


def read_gmsh(path: Path):
    """(seconds, solids, volume) by gmsh's OpenCASCADE importer, or None without gmsh."""
    try:
        import gmsh
    except ImportError:
        return None
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        t = time.perf_counter()
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        vols = gmsh.model.getEntities(3)
        v = sum(gmsh.model.occ.getMass(3, tag) for _, tag in vols)
        return time.perf_counter() - t, len(vols), v
    finally:
        gmsh.finalize()


def stage_table(design, analysis, repeat: int, reference_3d: bool) -> list[tuple]:
    """(stage, seconds now, seconds before or None)."""
    from gearcad.checks import pipeline
    from gearcad.checks.clearance import ClearanceEngine
    from gearcad.checks.interference_3d import build_meshes, check_3d
    from gearcad.checks.settings import resolve_settings
    from gearcad.core.analysis import analyze
    from gearcad.core.kinematics import make_kinematics
    from gearcad.solids.build import make_parts
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import (CircularSpline, Flexspline, WaveGeneratorBearing,
                                      WaveGeneratorCam)

    rows = []
    t, _ = median_time(lambda: analyze(design), repeat)
    rows.append(("conjugate analysis (warm process)", t, None))
    from gearcad.core.conjugate import max_depth
    a0 = analyze(design)
    t_new, _ = median_time(lambda: max_depth(a0.kinematics, a0.profile, a0.roots.xy), repeat)
    t_old, _ = median_time(lambda: max_depth(a0.kinematics, a0.profile, a0.roots.xy, iters=30,
                                             fast=False), repeat)
    rows.append(("  of it: contact test (now / exhaustive, 30 golden steps)", t_new, t_old))
    dims = part_dims(design, analysis)
    for name, new, old in (
            ("solid: flexspline", lambda: Flexspline(analysis, dims.flexspline),
             lambda: Flexspline(analysis, dims.flexspline, sectors=False)),
            ("solid: circular spline", lambda: CircularSpline(analysis, dims.circular_spline),
             lambda: CircularSpline(analysis, dims.circular_spline, sectors=False))):
        t_new, _ = median_time(new, repeat)
        t_old, _ = median_time(old, repeat)
        rows.append((name + " (caps in sectors / one face)", t_new, t_old))
    t, _ = median_time(lambda: (WaveGeneratorCam(analysis, dims.wave_generator),
                                WaveGeneratorBearing(analysis, dims.wave_generator)), repeat)
    rows.append(("solid: wave generator (cam + ring)", t, None))
    dims_, parts, checks, _ = make_parts(design, analysis, None)
    # for the STEP table: never meshed, never written (the earlier files carry p-curves, and
    # OCCT's writer fails on a second p-curve write of the same wave generator compound)
    fresh = make_parts(design, analysis, None)[1]
    old_parts = {"flexspline": Flexspline(analysis, dims.flexspline, sectors=False),
                 "circular_spline": CircularSpline(analysis, dims.circular_spline,
                                                   sectors=False),
                 "wave_generator": make_parts(design, analysis, None)[1]["wave_generator"]}

    with tempfile.TemporaryDirectory() as tmp:
        from gearcad.solids.build import build_all
        built = (dims_, parts, checks, 0.0)
        for fmt in ("step", "stl", "dxf"):
            t, _ = median_time(lambda: build_all(design, analysis, Path(tmp) / fmt, (fmt,),
                                                 progress=None, built=built), 1)
            rows.append((f"export: {fmt.upper()}" + (" (3 parts + assembly)" if fmt == "step"
                                                      else ""), t, None))

    s = resolve_settings(design, "exact", True, 1001, None)
    ctx = pipeline.prepare(design, s, analysis, None)
    for name, stage in pipeline.STAGES:
        if name == "mesh_3d":
            continue
        t, ctx.results[name] = median_time(lambda: stage(ctx), 1)
        rows.append((f"check: {name}", t, None))
    eng = ClearanceEngine(analysis.profile, analysis.cs, make_kinematics(design, "exact"))
    from gearcad.checks.clearance import sweep
    from gearcad.checks.coning import coning_check, coning_factors
    t_new, sw = median_time(lambda: sweep(eng, s.angles), repeat)
    t_old, _ = median_time(lambda: sweep(eng, s.angles, by_period=False), repeat)
    rows.append(("  2D sweep alone (by tooth period / every tooth)", t_new, t_old))
    f = coning_factors(design, s.cup_length)
    t_new, _ = median_time(lambda: coning_check(design, analysis.profile, analysis.cs, f,
                                                s.angles, s.backlash_teeth, nominal=(eng, sw)),
                           repeat)
    t_old, _ = median_time(lambda: coning_check(design, analysis.profile, analysis.cs, f,
                                                s.angles, s.backlash_teeth), repeat)
    rows.append(("  coning alone (nominal section reused / own sweep)", t_new, t_old))
    t_new, r_new = median_time(lambda: check_3d(eng, angles=s.angles_3d, tol=s.tessellation),
                               repeat)
    t_old = None
    if reference_3d:
        models = build_meshes(eng, s.tessellation, ring=True)
        t_old, r_old = median_time(lambda: check_3d(eng, angles=s.angles_3d,
                                                    tol=s.tessellation, models=models,
                                                    method="ring"), 1)
        import numpy as np
        dev = float(np.abs(r_new["clearance_3d"] - r_old["clearance_3d"]).max())
        same = bool((r_new["collide_3d"] == r_old["collide_3d"]).all())
        print(f"3D check, ring piece vs whole ring: same verdicts {same}, largest clearance "
              f"difference {dev:.1e} mm, {r_new['pairs']} placements, "
              f"{r_new['collisions_3d']} collisions, {r_new['unexplained']} unexplained")
    rows.append((f"check: 3D ({s.angles_3d} angles; piece / whole ring)", t_new, t_old))
    ctx.results["mesh_3d"] = r_new
    rep = pipeline.report_dict(ctx)
    with tempfile.TemporaryDirectory() as tmp:
        t, _ = median_time(lambda: pipeline.write_report(ctx, dict(rep), tmp), 1)
    rows.append(("check: report (plots, HTML, JSON)", t, None))
    return rows, fresh, old_parts


def step_table(parts, old_parts, analysis) -> list[dict]:
    from gearcad.solids import export as E
    from gearcad.solids.build import solid_volume
    from gearcad.solids.dims import PART_NAMES
    from gearcad.solids.step_assembly import write_assembly

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in ("flexspline", "circular_spline", "wave_generator", "assembly"):
            row = {"part": name}
            for tag, pp, pc in (("before", old_parts, True), ("now", parts, False)):
                path = tmp / f"{tag}_{name}.step"
                shape = E.assembly(pp) if name == "assembly" else pp[name]
                t = time.perf_counter()
                if name == "assembly" and tag == "now":      # composed from the part files
                    write_assembly([tmp / f"now_{n}.step" for n in PART_NAMES], path,
                                   E.ASSEMBLY_NAME)
                else:
                    E.export_step(shape, path, pcurves=pc and name != "assembly")
                row[f"{tag}_write_s"] = time.perf_counter() - t
                row[f"{tag}_mb"] = path.stat().st_size / 1e6
                row[f"{tag}_read_ocp_s"] = read_ocp(path)
                t_b, vol, valid = read_build123d(path)
                row[f"{tag}_read_b123d_s"] = t_b
                row[f"{tag}_valid"] = valid
                ref = (sum(solid_volume(pp[n]) for n in ("flexspline", "circular_spline",
                                                           "wave_generator"))
                       if name == "assembly" else solid_volume(pp[name]))
                row[f"{tag}_volume_rel"] = abs(vol - ref) / ref
                g = read_gmsh(path)
                if g is not None:
                    row[f"{tag}_read_gmsh_s"] = g[0]
                    row[f"{tag}_gmsh_solids"] = g[1]
                    row[f"{tag}_gmsh_volume_rel"] = abs(g[2] - ref) / ref
                if tag == "now":
                    row["entities_now"] = dict(step_entities(path).most_common(6))
                else:
                    row["entities_before"] = dict(step_entities(path).most_common(6))
            out.append(row)
    return out


def processes(design, repeat: int, before: Path | None) -> dict:
    from gearcad.solids.dims import part_dims
    from gearcad.core.analysis import analyze

    b = part_dims(design, analyze(design)).flexspline.face_width
    m = design.module
    py = sys.executable
    times: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    have_pg = subprocess.run([py, "-c", "import py_gearworks"],
                             capture_output=True).returncode == 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # each in its own tree as the working directory: ``python -m`` puts it first on the path
        jobs = {"gearcad run": ([py, "-m", "gearcad", "run", str(REFERENCE), "--out",
                                 str(tmp / "run")], ROOT),
                "gearcad build --formats step": ([py, "-m", "gearcad", "build", str(REFERENCE),
                                                  "--out", str(tmp / "build"), "--formats",
                                                  "step"], ROOT)}
        if have_pg:
            jobs["py_gearworks SpurGear(160) + SpurRingGear(162) to STEP"] = (
                [py, "-c", PY_GEARWORKS, str(m), str(b), str(tmp)], tmp)
        if before is not None:
            jobs["gearcad run (before: --before checkout)"] = (
                [py, "-m", "gearcad", "run", str(before / "templates" / REFERENCE.name),
                 "--out", str(tmp / "before")], before)
        for _ in range(repeat):
            for name, (cmd, tree) in jobs.items():
                env = tree_env(tree if tree != tmp else ROOT)
                wall, c = run_process(cmd, env, cwd=tree)
                times.setdefault(name, []).append(wall)
                cpu.setdefault(name, []).append(c)
    return {k: statistics.median(v) for k, v in times.items()} | {
        "_samples": times, "_cpu": cpu, "_have_pg": have_pg}


def cold_analysis(repeat: int) -> dict:
    rows = []
    for _ in range(repeat):
        t = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", COLD, str(REFERENCE)], capture_output=True,
                           text=True, env=tree_env(ROOT), cwd=ROOT)
        wall = time.perf_counter() - t
        if p.returncode != 0:
            raise SystemExit(p.stderr[-2000:])
        r = json.loads(p.stdout.strip().splitlines()[-1])
        r["process_s"] = wall
        rows.append(r)
    med = {k: statistics.median(r[k] for r in rows)
           for k in ("import_s", "load_s", "analysis_s", "process_s")}
    med["parts_s"] = {k: statistics.median(r["parts_s"][k] for r in rows)
                      for k in rows[0]["parts_s"]}
    return med


def _cold_and_processes(design, repeat: int, args, result: dict) -> None:
    cold = cold_analysis(max(repeat, 3))
    p = cold["parts_s"]
    print(f"\ncold analysis (fresh process, median): analysis {cold['analysis_s'] * 1e3:.0f} ms "
          f"(roots {p['roots'] * 1e3:.0f} ms, contact test {p['contact'] * 1e3:.0f} ms, fits "
          f"{p['flank'] * 1e3:.0f} ms); imports {cold['import_s'] * 1e3:.0f} ms; whole process "
          f"{cold['process_s'] * 1e3:.0f} ms")
    result["cold_analysis"] = cold

    if not args.quick:
        pr = processes(design, repeat, args.before)
        print(f"\nwhole processes (interleaved, {repeat} each; s): wall median, wall min, "
              f"CPU median (user + system, with children)")
        for k, v in pr.items():
            if not k.startswith("_"):
                print(f"  {k:58s} {v:7.2f} {min(pr['_samples'][k]):7.2f} "
                      f"{statistics.median(pr['_cpu'][k]):7.2f}")
        base = next((v for k, v in pr.items() if k.startswith("py_gearworks")), None)
        if base:
            print(f"  ratio gearcad run / py_gearworks:           {pr['gearcad run'] / base:5.2f}"
                  f"  (aim <= 2.0)")
            print(f"  ratio gearcad build --formats step / py_gw: "
                  f"{pr['gearcad build --formats step'] / base:5.2f}  (aim <= 1.0)")
        if base:
            mins = {k: min(v) for k, v in pr["_samples"].items()}
            b_min = next(v for k, v in mins.items() if k.startswith("py_gearworks"))
            print(f"  ratios of the fastest runs (least disturbed): run "
                  f"{mins['gearcad run'] / b_min:5.2f}, build --formats step "
                  f"{mins['gearcad build --formats step'] / b_min:5.2f}")
            cm = {k: statistics.median(v) for k, v in pr["_cpu"].items()}
            b_cpu = next(v for k, v in cm.items() if k.startswith("py_gearworks"))
            print(f"  ratios of the CPU seconds: run {cm['gearcad run'] / b_cpu:5.2f}, build "
                  f"--formats step {cm['gearcad build --formats step'] / b_cpu:5.2f}")
        before = pr.get("gearcad run (before: --before checkout)")
        if before:
            c = {k: statistics.median(v) for k, v in pr["_cpu"].items()}
            print(f"  ratio gearcad run now / before:             {pr['gearcad run'] / before:5.2f}"
                  f" wall, {c['gearcad run'] / c['gearcad run (before: --before checkout)']:5.2f}"
                  f" CPU")
        result["processes"] = pr


def _processes_only(design, repeat: int, args) -> int:
    result: dict = {}
    _cold_and_processes(design, repeat, args, result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))
    return 0


def main(argv=None) -> int:
    global REFERENCE
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--before", type=Path, default=None,
                    help="a checkout of an earlier version: its `gearcad run` is timed too")
    ap.add_argument("--quick", action="store_true",
                    help="one repeat, no whole-ring 3D reference, no whole processes")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers as JSON")
    ap.add_argument("--processes-only", action="store_true",
                    help="only the whole processes and the cold analysis")
    ap.add_argument("--template", type=Path, default=REFERENCE,
                    help="the design to time (default: the published one)")
    args = ap.parse_args(argv)
    REFERENCE = args.template.resolve()
    repeat = 1 if args.quick else args.repeat

    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design

    design = load_design(REFERENCE)
    analysis = analyze(design)
    result: dict = {}

    if args.processes_only:
        return _processes_only(design, repeat, args)
    rows, parts, old_parts = stage_table(design, analysis, repeat, not args.quick)
    print(f"\nstages of the main job, reference design (median of {repeat}; s)")
    print(f"{'stage':58s} {'now':>8s} {'before':>8s} {'ratio':>6s}")
    for name, now, old in rows:
        ratio = f"{now / old:6.2f}" if old else ""
        print(f"{name:58s} {now:8.3f} {'' if old is None else f'{old:8.3f}':>8} {ratio}")
    result["stages"] = [{"stage": n, "now_s": a, "before_s": b} for n, a, b in rows]

    steps = step_table(parts, old_parts, analysis)
    print("\nSTEP files (before: caps as one face, p-curves; now: caps in sectors, no p-curves)")
    print(f"{'part':16s} {'MB':>13s} {'write s':>13s} {'read OCP s':>13s} "
          f"{'read b123d s':>13s} {'read gmsh s':>13s}  volume rel (b123d, gmsh), valid")
    for r in steps:
        def pair(k):
            a, b = r.get(f"before_{k}"), r.get(f"now_{k}")
            return "-" if a is None else f"{a:6.2f}>{b:6.2f}"
        print(f"{r['part']:16s} {pair('mb'):>13s} {pair('write_s'):>13s} "
              f"{pair('read_ocp_s'):>13s} {pair('read_b123d_s'):>13s} "
              f"{pair('read_gmsh_s'):>13s}  {r['now_volume_rel']:.1e}, "
              f"{r.get('now_gmsh_volume_rel', float('nan')):.1e}, {r['now_valid']}")
    for r in steps:
        print(f"  {r['part']}: before {r['entities_before']}")
        print(f"  {r['part']}: now    {r['entities_now']}")
    result["step"] = steps

    _cold_and_processes(design, repeat, args, result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
