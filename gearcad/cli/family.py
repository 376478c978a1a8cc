"""``gearcad family FAMILY.toml``: a whole gear family, members in parallel."""

from __future__ import annotations

import argparse
import os

from gearcad.cli import count, positive
from gearcad.core import outputs
from gearcad.core.design import check_name
from gearcad.family.members import load_family
from gearcad.family.runner import run_family


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("family", help="TOML family template ([family] + [[member]] tables)")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="output root; writes DIR/<family>/")
    p.add_argument("--jobs", type=count(1, 1024), default=max(1, (os.cpu_count() or 2)),
                   metavar="N",
                   help="members run at once (default: the number of cores)")
    p.add_argument("--timeout", type=positive, default=900.0, metavar="S",
                   help="seconds per member before it is stopped and tagged TIMEOUT")
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the CS design of every member")
    p.add_argument("--samples", type=count(11, 200000), default=1001, metavar="N",
                   help="profile samples of each analysis")
    p.add_argument("--formats", default="step,stl,dxf",
                   help="solid export formats, comma-separated subset of step,stl,dxf")
    p.add_argument("--angles", type=count(3, 100000), default=181, metavar="N",
                   help="WG angles per lobe in the 2D sweep")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D trimesh/FCL check")
    p.add_argument("--skip-build", action="store_true", help="no solids")
    p.add_argument("--skip-check", action="store_true", help="no meshing checks")


def run(args) -> int:
    fam = load_family(args.family)
    check_name(fam.name, "family.name")
    with outputs.design_output(args.out, fam.name):
        return run_family(args)
