"""``gearcad sensitivity TEMPLATE``: central differences and Monte Carlo over the tooth
tolerances ([tolerances] template keys), as a table, JSON and a tornado plot."""

from __future__ import annotations

import argparse

from gearcad.cli import count
from gearcad.files import outputs
from gearcad.files.templates import load_design
from gearcad.engineering.sensitivity import sensitivity
from gearcad.engineering.sensitivity_report import plot, table

def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the conjugate analyses")
    p.add_argument("--samples", type=count(11, 200000), default=401, metavar="N",
                   help="profile samples of each analysis")
    p.add_argument("--monte-carlo", type=count(0, 1_000_000), default=0, metavar="N",
                   help="also draw N designs uniformly within the tolerances")
    p.add_argument("--seed", type=count(0, 2**63 - 1), default=1,
                   help="seed of the Monte Carlo draws")
    p.add_argument("--json", metavar="PATH", help="write the study as JSON")
    p.add_argument("--plot", metavar="PATH", help="tornado plot of the flank shifts (PNG)")


def run(args) -> int:
    design = load_design(args.template)
    from gearcad.checks.axial import nominal_min_clearance

    def min_clearance(nominal, a):   # the toleranced FS against the nominal CS
        # (a modified design: its nominal section's modified tooth)
        return {"min_clearance": nominal_min_clearance(a.design, a.profile, nominal.cs)}

    s = sensitivity(design, args.principle, args.samples, monte_carlo=args.monte_carlo,
                    seed=args.seed, progress=lambda m: print(m, flush=True),
                    measure=min_clearance)
    print(table(s))
    if args.json:
        outputs.write_json(args.json, s.as_dict())
        print(f"wrote {args.json}")
    if args.plot:
        plot(s, args.plot)
        print(f"wrote {args.plot}")
    return 0
