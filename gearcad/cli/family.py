"""``gearcad family FAMILY.toml``: a whole gear family, members in parallel, resumable."""

from __future__ import annotations

import argparse
import os

from gearcad.cli import HelpFormatter, add_pipeline_arguments, count, positive
from gearcad.family.runner import run_family

HELP = """\
Runs every member of a family file ([family] + [sweep] and/or [[member]] tables) with
`gearcad run`, each in a process of its own with a timeout. Members whose inputs are unchanged
and whose outputs are complete are reused (--force runs them again), so an interrupted family
completes on the next run. Writes OUT/<family>/: <member>.toml, <member>/, <member>.log,
manifest.csv, manifest.json, summary.csv, family.png. Member status: OK, WARNINGS,
INTERFERENCE, INVALID_INPUT, SOLVE_FAILED, NOT_SOLID, TIMEOUT, CRASH. Exit status: 0 every
member ran and meshes (warnings allowed), 3 some member interferes, 1 some member failed,
2 bad family file or flag, 130 interrupted, 143 terminated (the finished members are kept,
the others keep their earlier outputs: run the same command again to complete the family). A
member's folder is replaced only once its new one is complete."""


class _Formatter(argparse.RawDescriptionHelpFormatter, HelpFormatter):
    pass


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = HELP
    p.formatter_class = _Formatter
    p.add_argument("family", help="TOML family template ([family] + [sweep] / [[member]])")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="output root; writes DIR/<family>/")
    p.add_argument("--jobs", type=count(1, 1024), default=max(1, (os.cpu_count() or 2)),
                   metavar="N",
                   help="members run at once on this machine")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the members on a Dask cluster instead: tcp://HOST:PORT of a "
                        "running scheduler, or local:N for a LocalCluster of N workers on "
                        "this machine (needs gearcad[family]); the output tree is the same")
    p.add_argument("--force", action="store_true",
                   help="run every member again, even those whose outputs are up to date")
    p.add_argument("--timeout", type=positive, default=900.0, metavar="S",
                   help="seconds per member before it is stopped and tagged TIMEOUT")
    p.add_argument("--synthesize", action="store_true",
                   help="synthesise each member's tooth first (gearcad design with the "
                        "family's [synthesis] settings), as [family] synthesize = true does")
    add_pipeline_arguments(p, angles_default=None)

def run(args) -> int:
    return run_family(args)
