"""``gearcad run TEMPLATE``: the main job. The conjugate analysis, the solids and the meshing
checks of one design, into ``out/<name>/``:

    analysis.json, conjugate.png               (gearcad analyze)
    *.step, *.stl, profiles.dxf, design.json   (gearcad build)
    check/report.html, report.json, *.png      (gearcad check)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from . import atomic
from .analysis import analyze
from .analyze_cmd import contact_summary, summary, theory_agreement
from .contact import contact_quantities
from .design import Design, load_design

STEPS = ("analyze", "build", "check")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--out", default="out", help="output root (default out/)")
    add_pipeline_arguments(p)
    p.add_argument("--derive-offsets", action="store_true",
                   help="derive lf and Xf so that the profile is exactly G1")


def add_pipeline_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the CS design (the checks always move the FS exactly)")
    p.add_argument("--samples", type=int, default=1001, help="profile samples along s")
    p.add_argument("--formats", default="step,stl,dxf", help="solid export formats")
    p.add_argument("--angles", type=int, default=181, help="WG angles per lobe in the checks")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D trimesh check")
    p.add_argument("--skip-build", action="store_true", help="no solids")
    p.add_argument("--skip-check", action="store_true", help="no meshing checks")


def pipeline(design: Design, out_dir: Path, principle: str = "exact", samples: int = 1001,
             formats=("step", "stl", "dxf"), angles: int = 181, run_3d: bool = True,
             steps=STEPS, progress=print) -> dict:
    """Analysis, solids and checks of one design into ``out_dir``; returns what it wrote."""
    out_dir = Path(out_dir)
    result: dict = {"name": design.name, "out": str(out_dir)}
    n = len(steps)
    progress(f"[1/{n}] conjugate analysis ({principle}) ...")
    a = analyze(design, principle, "envelope", samples)
    agreement = theory_agreement(a)
    cq = contact_quantities(a)
    progress(summary(a, agreement, cq))
    data = a.as_dict()
    data["theory_agreement_rad"] = agreement
    data["contact_quantities"] = contact_summary(cq)
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic.write_json(out_dir / "analysis.json", data)
    from .plots import plot_analysis

    plot_analysis(a, out_dir / "conjugate.png")
    progress(f"  wrote {out_dir / 'analysis.json'}, {out_dir / 'conjugate.png'}")
    result["analysis"] = {"concave": a.cs.concave.as_dict(),
                          "convex": a.cs.convex.as_dict() if a.cs.convex else None,
                          "root_radius": a.cs.root_radius, "tip_radius": a.cs.tip_radius}
    k = 1
    if "build" in steps:
        k += 1
        progress(f"[{k}/{n}] solids ...")
        from .solids.build_cmd import build_all

        result["build"] = build_all(design, a, out_dir, formats=tuple(formats), progress=progress)
    if "check" in steps:
        k += 1
        progress(f"[{k}/{n}] meshing checks ...")
        from .check_cmd import check_all

        report = check_all(design, out_dir, angles=angles, cs_principle=principle,
                           progress=progress, analysis=a, run_3d=run_3d)
        # the full report is check/report.json; the job's result keeps the verdict and paths
        result["check"] = {k: report[k] for k in ("summary", "backlash", "paths", "timings_s")
                           if k in report}
    return result


def steps_from_args(args) -> tuple[str, ...]:
    return tuple(s for s in STEPS if not (s == "build" and args.skip_build)
                 and not (s == "check" and args.skip_check))


def run(args) -> int:
    t0 = time.perf_counter()
    design = load_design(args.template, derive_offsets=True if args.derive_offsets else None)
    out_dir = Path(args.out) / design.name
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    result = pipeline(design, out_dir, args.principle, args.samples, formats, args.angles,
                      not args.no_3d, steps_from_args(args),
                      progress=lambda m: print(m, flush=True))
    result["seconds"] = round(time.perf_counter() - t0, 2)
    atomic.write_json(out_dir / "result.json", result)
    print(f"done in {time.perf_counter() - t0:.1f} s: {out_dir}")
    return 0
