"""``gearcad analyze TEMPLATE``: the conjugate analysis as a readable summary, JSON and a plot."""

from __future__ import annotations

import argparse

from gearcad.cli import count
from gearcad.files import outputs
from gearcad.core.analysis import analyze, theory_agreement
from gearcad.files.templates import load_design
from gearcad.engineering.analysis_report import analysis_record, summary
from gearcad.engineering.contact import contact_quantities


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="exact (arc-length integration) or approximate (small deformation)")
    p.add_argument("--theory", choices=("envelope", "kinematic"), default="envelope",
                   help="form of the meshing equation")
    p.add_argument("--samples", type=count(11, 200000), default=1001,
                   help="profile samples along the arc length s (11 to 200000)")
    p.add_argument("--json", metavar="PATH", help="write the analysis as JSON")
    p.add_argument("--plot", metavar="PATH", help="write the profile/root-diagram PNG")
    p.add_argument("--derive-offsets", action="store_true",
                   help="derive lf and Xf so that the profile is exactly G1, and report the change")


def run(args) -> int:
    design = load_design(args.template, derive_offsets=True if args.derive_offsets else None)
    a = analyze(design, args.principle, args.theory, args.samples)
    agreement = theory_agreement(a)
    cq = contact_quantities(a)
    print(summary(a, agreement, cq))
    if args.json:
        outputs.write_json(args.json, analysis_record(a, agreement, cq))
        print(f"wrote {args.json}")
    if args.plot:
        from gearcad.pictures.conjugate import plot_analysis

        plot_analysis(a, args.plot)
        print(f"wrote {args.plot}")
    return 0
