"""``gearcad run TEMPLATE``: the main job. The conjugate analysis, the solids and the meshing
checks of one design, into ``out/<name>/``:

    analysis.json, conjugate.png               (gearcad analyze)
    *.step, *.stl, profiles.dxf, design.json   (gearcad build)
    check/report.html, report.json, *.png      (gearcad check)
    result.json                                (the verdict, its warnings and paths)

``--fs-step`` and ``--cs-step`` give STEP files the mesh check judges instead of the built
parts (the solids are still built and exported from the design).

Exit status 0 when the set meshes (or was not checked), 3 when it interferes beyond the
penetration tolerance in any section of the face width; the last line printed is the verdict with its depth and where.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gearcad.api import STEPS, exit_status
from gearcad.api import run as run_job
from gearcad.cli import add_pipeline_arguments
from gearcad.cli.check import EXIT_NOTE
from gearcad.files import outputs
from gearcad.core.errors import DesignError
from gearcad.files.templates import load_design


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--out", default="out", metavar="DIR", help="output root; writes DIR/<name>/")
    add_pipeline_arguments(p, angles_default=None)
    p.add_argument("--derive-offsets", action="store_true",
                   help="derive lf and Xf so that the profile is exactly G1")
    p.add_argument("--fs-step", default=None, metavar="FILE",
                   help="the mesh check judges this STEP file as the flexspline instead of "
                        "the built one (checked first for being this design's part; the "
                        "solids are still built and exported)")
    p.add_argument("--cs-step", default=None, metavar="FILE",
                   help="the mesh check judges this STEP file as the circular spline instead "
                        "of the built one (as --fs-step)")
    p.add_argument("--exact-spline", action="store_true",
                   help="CS flanks as splines through the exact conjugate points "
                        "(circular_spline.exact_spline = true); the mesh check reads them")
    p.epilog = EXIT_NOTE


def steps_from_args(args) -> tuple[str, ...]:
    return tuple(s for s in STEPS if not (s == "build" and args.skip_build)
                 and not (s == "check" and args.skip_check))


def given_steps(args) -> dict:
    """``--fs-step`` and ``--cs-step`` as the API's ``fs_step`` and ``cs_step``, checked before
    any work: each an existing file, and the mesh check that judges them not turned off."""
    out = {}
    for flag, key in (("--fs-step", "fs_step"), ("--cs-step", "cs_step")):
        path = getattr(args, key)
        if path is None:
            continue
        if not Path(path).is_file():
            raise DesignError(f"{flag} {path}: no such file")
        if args.no_3d or args.skip_check:
            raise DesignError(f"{flag}: the given part is judged by the mesh check, which "
                              f"{'--no-3d' if args.no_3d else '--skip-check'} turns off")
        out[key] = path
    return out


def run(args) -> int:
    t0 = time.perf_counter()
    given = given_steps(args)
    design = load_design(args.template, derive_offsets=True if args.derive_offsets else None,
                         exact_spline=True if args.exact_spline else None)
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    with outputs.design_output(args.out, design.name) as out_dir:
        result = run_job(design, out_dir, args.principle, args.samples, formats, args.angles,
                         not args.no_3d, steps_from_args(args),
                         progress=lambda m: print(m, flush=True), loaded=not args.skip_load,
                         **given)
        result["seconds"] = round(time.perf_counter() - t0, 2)
        outputs.write_json(out_dir / "result.json", result)
    print(f"done in {time.perf_counter() - t0:.1f} s: {out_dir}")
    if "check" in result:
        from gearcad.checks.pipeline import verdict_lines

        report = {"summary": result["check"]["summary"], "warnings": result["warnings"]}
        for line in verdict_lines(report):
            print(line, flush=True)
    else:
        for w in result["warnings"]:
            print(f"  warning: {w}", flush=True)
    return exit_status(result)
