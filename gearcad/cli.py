"""Command line: ``gearcad analyze|build|check|run TEMPLATE ...``.

Each subcommand lives in its own module, which provides ``add_arguments(parser)`` and
``run(args) -> int``; heavy layers (build123d, trimesh) are imported only by the subcommand
that needs them. Domain errors print one line and exit with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import BuildError, DesignError, GearcadError, SolveError

# failure tags (as in the stability runs of style.md); written to $GEARCAD_STATUS_FILE if set
TAGS = ((DesignError, "INVALID_INPUT"), (SolveError, "SOLVE_FAILED"), (BuildError, "NOT_SOLID"))

SUBCOMMANDS = {
    "analyze": ("gearcad.analyze_cmd", "conjugate analysis: summary, JSON and plot"),
    "build": ("gearcad.solids.build_cmd", "solids: STEP, STL, DXF and design.json"),
    "check": ("gearcad.check_cmd", "meshing checks: interference, backlash, report"),
    "run": ("gearcad.run_cmd", "the main job: analysis, solids and checks into out/<name>/"),
    "sensitivity": ("gearcad.sensitivity_cmd", "how the CS flank moves with tooth tolerances"),
    "render": ("gearcad.mesh_render", "a shaded PNG of STL meshes (documentation, quick looks)"),
    "family": ("gearcad.family_cmd", "a whole gear family from a family template, in parallel"),
}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gearcad", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name, (module, helptext) in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=helptext, description=helptext)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("gearcad"):
                sp.set_defaults(_missing=module)
                continue
            sp.set_defaults(_missing_dep=str(exc.name))
            sp.add_argument("rest", nargs=argparse.REMAINDER)
            continue
        mod.add_arguments(sp)
        sp.set_defaults(_run=mod.run)
    return p


def _write_status(exc: GearcadError) -> None:
    import json
    import os

    path = os.environ.get("GEARCAD_STATUS_FILE")
    if path:
        tag = next((t for cls, t in TAGS if isinstance(exc, cls)), "FAILED")
        with open(path, "w", encoding="utf-8") as fh:
            json.dump({"status": tag, "message": str(exc)}, fh)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if getattr(args, "_missing_dep", None):
        print(f"gearcad {args.command}: needs the package {args._missing_dep!r}; "
              f"install with: pip install 'gearcad[all]'", file=sys.stderr)
        return 2
    if getattr(args, "_missing", None):
        print(f"gearcad {args.command}: not available in this version", file=sys.stderr)
        return 2
    try:
        return int(args._run(args) or 0)
    except GearcadError as exc:
        print(f"gearcad: error: {exc}", file=sys.stderr)
        _write_status(exc)
        return 2
    except KeyboardInterrupt:
        print("gearcad: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (head, less)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
