"""``gearcad check TEMPLATE``: the meshing checks of one design into ``<out>/<name>/check/``.

Exit status 0 when the set meshes, 3 when it interferes beyond the penetration tolerance (the
coning sections count only with ``[check] coning_in_verdict = true`` or ``--coning-verdict``);
the last line printed is the verdict with its depth and where."""

from __future__ import annotations

import argparse

from gearcad.checks.pipeline import check_all, exit_status, verdict_lines
from gearcad.checks.settings import resolve_settings
from gearcad.cli import count, number, positive
from gearcad.files import outputs
from gearcad.files.templates import load_design
from gearcad.core.errors import DesignError


EXIT_NOTE = ("Exit status: 0 the set meshes; 3 it interferes beyond the penetration tolerance "
             "(the CS flank as built from the exact conjugate, or [check] "
             "allowed_penetration; coning sections count with --coning-verdict); 2 bad input "
             "or a failed solve/build; 130 interrupted; 143 terminated. The last line printed "
             "is the verdict, its depth and where.")

#: the flag of each check setting, for the one-line error about a bad value
FLAGS = {"angles": "--angles", "angles_3d": "--angles-3d", "tessellation": "--tessellation",
         "contact_tol": "--contact-tol", "backlash_teeth": "--backlash-teeth",
         "cup_length": "--cup-length", "coning_in_verdict": "--coning-verdict"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="output root; writes DIR/<name>/check/")
    p.add_argument("--angles", type=count(3, 100000), default=None, metavar="N",
                   help="WG angles over one lobe period in the 2D sweep (template [check] "
                        "angles, else 181)")
    p.add_argument("--cs-principle", choices=("exact", "approximate"), default="exact",
                   help="principle the CS is designed with (the FS always moves exactly)")
    p.add_argument("--samples", type=count(11, 200000), default=1001, metavar="N",
                   help="profile samples of the analysis")
    p.add_argument("--tessellation", type=number(0.0, 0.01, lo_open=True), default=None, metavar="MM",
                   help="chord sagitta of the 3D meshes, mm (else 2e-5 = 0.02 um)")
    p.add_argument("--angles-3d", type=count(1, 10000), default=None, metavar="N",
                   help="WG angles of the 3D check (else 37)")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D trimesh/FCL check")
    p.add_argument("--contact-tol", type=positive, default=None, metavar="MM",
                   help="clearance counted as contact, mm (else 0.001)")
    p.add_argument("--backlash-teeth", type=count(1), default=None, metavar="N",
                   help="teeth from the major axis in the backlash table, at most "
                        "z1/(2 lobes) + 1 (template [check] backlash_teeth, else 10)")
    p.add_argument("--coning", type=number(0.0, 2.0, lo_open=True), nargs=3, default=None,
                   metavar=("FRONT", "MIDDLE", "REAR"),
                   help="w0 factors of the coning sections (else the linear cup model)")
    p.add_argument("--cup-length", type=positive, default=None, metavar="MM",
                   help="cup length for the linear coning model, mm (else the FS length)")
    p.add_argument("--no-coning", action="store_true", help="skip the coning sections")
    p.add_argument("--coning-verdict", action="store_true", default=None,
                   help="the coning sections set the verdict and exit status too (template "
                        "[check] coning_in_verdict)")
    p.epilog = EXIT_NOTE


def run(args) -> int:
    design = load_design(args.template)
    if args.samples < 11:
        raise DesignError(f"--samples = {args.samples}: must be at least 11")
    settings = resolve_settings(
        design, args.cs_principle, not args.no_3d, args.samples,
        False if args.no_coning else (tuple(args.coning) if args.coning else None), FLAGS,
        angles=args.angles, angles_3d=args.angles_3d, tessellation=args.tessellation,
        contact_tol=args.contact_tol, backlash_teeth=args.backlash_teeth,
        cup_length=args.cup_length, coning_in_verdict=args.coning_verdict)
    with outputs.design_output(args.out, design.name) as out_dir:
        report = check_all(design, out_dir, settings=settings)
    for line in verdict_lines(report):
        print(line, flush=True)
    return exit_status(report)
