"""``gearcad build TEMPLATE``: the solids of one design and their exports into ``<out>/<name>/``."""

from __future__ import annotations

import argparse
import time

from gearcad.cli import count, positive
from gearcad.files import outputs
from gearcad.api import analyze
from gearcad.files.templates import load_design
from gearcad.solids.build import _formats, build_all
from gearcad.solids.worker import start_build


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", metavar="TEMPLATE", help="design template (TOML)")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="output root; files go to DIR/<name>/ (default: out)")
    p.add_argument("--formats", default="step,stl,dxf",
                   help="comma-separated subset of step,stl,dxf,drawing,cutting (design.json is "
                        "always written; drawing: tooth_data.json and the part drawings; "
                        "cutting: the CS tooth space for wire EDM and the flank points)")
    p.add_argument("--stl-tolerance", type=positive, default=None, metavar="MM",
                   help="STL chord error on the tooth flanks, mm (default 1e-5; the rest of "
                        "each part uses max(1e-3, this))")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="conjugation principle of the CS flank (default: exact)")
    p.add_argument("--derive-offsets", action="store_true",
                   help="derive lf and Xf so that the FS profile is exactly G1")
    p.add_argument("--exact-spline", action="store_true",
                   help="CS flanks as splines through the exact conjugate points")
    p.add_argument("--samples", type=count(11, 200000), default=1001,
                   help="flank samples of the analysis (11 to 200000)")
    p.add_argument("--assembled", action="store_true",
                   help="also write the assembly as it runs at WG angle 0 (FS rim deformed, "
                        "teeth in mesh): assembly_meshing.step and assembly_meshing.glb")


def _analysis(design, args, t0):
    analysis = analyze(design, principle=args.principle, samples=args.samples)
    print(f"analysis ({args.principle}): {time.perf_counter() - t0:.2f} s; CS arc gap "
          f"{analysis.cs.gap * 1e3:.3f} um ({analysis.cs.gap_kind})", flush=True)
    return analysis


def run(args) -> int:
    t = time.perf_counter()
    formats = _formats(args.formats)
    design = load_design(args.template, derive_offsets=True if args.derive_offsets else None,
                         exact_spline=True if args.exact_spline else None)
    outputs.design_path(outputs.resolve_root(args.out), design.name)   # before any work
    with outputs.design_output(args.out, design.name) as out_dir:
        if not args.assembled:
            # the worker loads the CAD kernel while this process analyses
            worker = start_build(design, None, out_dir, formats, print,
                                 stl_tolerance=args.stl_tolerance)
            try:
                analysis = _analysis(design, args, t)
                worker.send_analysis(analysis)
                worker.result()
            finally:
                worker.close()
            return 0
        analysis = _analysis(design, args, t)
        from gearcad.solids.assembled import meshing_assembly, write_meshing
        from gearcad.solids.build import make_parts

        built = make_parts(design, analysis)
        build_all(design, analysis, out_dir, formats, args.stl_tolerance, built=built)
        t = time.perf_counter()
        asm = meshing_assembly(analysis, built[0], built[1])
        files = write_meshing(asm, out_dir)
        print(f"meshing assembly (WG angle 0; {asm.TRANSITION}): "
              + ", ".join(str(p) for p in files.values())
              + f", {time.perf_counter() - t:.2f} s")
    return 0
