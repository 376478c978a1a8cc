"""``gearcad check TEMPLATE``: the meshing checks of one design into ``<out>/<name>/check/``.

Exit status 0 when the set meshes, 3 when it interferes beyond the penetration tolerance in
any section of the face width (the 2D engine and the mesh check of the built parts; with
``[check] coning = false`` the nominal section only); the last line printed is the verdict with
its depth and where. ``--fs-step`` and ``--cs-step`` check given STEP files instead of the parts
built from the design."""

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
             "allowed_penetration) in any section of the face width; 2 bad input (a STEP "
             "file that is not this design's part included) or a failed solve/build; 130 "
             "interrupted; 143 terminated. The last line printed is the verdict, its depth "
             "and where.")

#: the flag of each check setting, for the one-line error about a bad value
FLAGS = {"angles": "--angles", "angles_3d": "--angles-3d", "tessellation": "--tessellation",
         "contact_tol": "--contact-tol", "backlash_teeth": "--backlash-teeth",
         "cup_length": "--cup-length", "sections": "--sections"}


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
    add_parts_check_arguments(p)
    p.add_argument("--no-3d", action="store_true",
                   help="skip the mesh check of the built parts (the 2D engine judges alone)")
    p.add_argument("--fs-step", default=None, metavar="FILE",
                   help="check this STEP file as the flexspline instead of building it")
    p.add_argument("--cs-step", default=None, metavar="FILE",
                   help="check this STEP file as the circular spline instead of building it")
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
    p.add_argument("--no-coning", action="store_true",
                   help="the nominal section only (as [check] coning = false; the verdict "
                        "says so)")
    p.epilog = EXIT_NOTE


def add_parts_check_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the mesh check of the built parts (``check`` and ``run``)."""
    p.add_argument("--tessellation", type=number(0.0, 0.001, lo_open=True), default=None,
                   metavar="MM", help="chord deflection of the built parts' meshes in the mesh "
                                      "check, mm (template [check] tessellation, else 4e-5)")
    p.add_argument("--angles-3d", type=count(1, 10000), default=None, metavar="N",
                   help="WG angles of the mesh check of the built parts (template [check] "
                        "angles_3d, else 37)")
    p.add_argument("--sections", type=count(1, 101), default=None, metavar="N",
                   help="axial sections of the mesh check, front to rear (template [check] "
                        "sections, else 3)")


def run(args) -> int:
    design = load_design(args.template)
    if args.samples < 11:
        raise DesignError(f"--samples = {args.samples}: must be at least 11")
    settings = resolve_settings(
        design, args.cs_principle, not args.no_3d, args.samples,
        False if args.no_coning else (tuple(args.coning) if args.coning else None), FLAGS,
        angles=args.angles, angles_3d=args.angles_3d, tessellation=args.tessellation,
        contact_tol=args.contact_tol, backlash_teeth=args.backlash_teeth,
        cup_length=args.cup_length, sections=args.sections)
    if (args.fs_step or args.cs_step) and not settings.run_3d:
        raise DesignError("--fs-step/--cs-step: the given parts are checked by the mesh "
                          "check, which --no-3d (or [check] parts_check = false) turns off")
    with outputs.design_output(args.out, design.name) as out_dir:
        report = check_all(design, out_dir, settings=settings, fs_step=args.fs_step,
                           cs_step=args.cs_step)
    for line in verdict_lines(report):
        print(line, flush=True)
    return exit_status(report)
