"""``gearcad run TEMPLATE``: the main job. The conjugate analysis, the solids and the meshing
checks of one design, into ``out/<name>/``:

    analysis.json, conjugate.png          (gearcad analyze)
    *.step, *.stl, profiles.dxf, design.json   (gearcad build)
    check/report.html, report.json, *.png (gearcad check)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from . import atomic
from .analysis import analyze
from .analyze_cmd import contact_summary, summary, theory_agreement
from .design import load_design


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--out", default="out", help="output root (default out/)")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the CS design (the checks always move the FS exactly)")
    p.add_argument("--samples", type=int, default=1001, help="profile samples along s")
    p.add_argument("--formats", default="step,stl,dxf", help="solid export formats")
    p.add_argument("--angles", type=int, default=181, help="WG angles per lobe in the checks")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D trimesh check")
    p.add_argument("--skip-build", action="store_true", help="no solids")
    p.add_argument("--skip-check", action="store_true", help="no meshing checks")
    p.add_argument("--derive-offsets", action="store_true",
                   help="derive lf and Xf so that the profile is exactly G1")


def run(args) -> int:
    t0 = time.perf_counter()
    design = load_design(args.template, derive_offsets=True if args.derive_offsets else None)
    out_dir = Path(args.out) / design.name
    print(f"[1/3] conjugate analysis ({args.principle}) ...", flush=True)
    a = analyze(design, args.principle, "envelope", args.samples)
    agreement = theory_agreement(a)
    print(summary(a, agreement))
    data = a.as_dict()
    data["theory_agreement_rad"] = agreement
    data["contact_quantities"] = contact_summary(a)
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic.write_json(out_dir / "analysis.json", data)
    from .plots import plot_analysis

    plot_analysis(a, out_dir / "conjugate.png")
    print(f"  wrote {out_dir / 'analysis.json'}, {out_dir / 'conjugate.png'}")
    if not args.skip_build:
        print("[2/3] solids ...", flush=True)
        from .solids.build_cmd import build_all

        formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
        build_all(design, a, out_dir, formats=formats, progress=print)
    if not args.skip_check:
        print("[3/3] meshing checks ...", flush=True)
        from .check_cmd import check_all

        check_all(design, out_dir, angles=args.angles, cs_principle=args.principle,
                  progress=print, analysis=a, run_3d=not args.no_3d)
    print(f"done in {time.perf_counter() - t0:.1f} s: {out_dir}")
    return 0
