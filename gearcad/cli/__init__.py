"""The command line: ``gearcad COMMAND ...`` (``gearcad --help`` lists the commands).

Each command lives in a module of its own in this package, with ``add_arguments(parser)`` and
``run(args) -> int``, and is a thin layer over :mod:`gearcad.api`; heavy layers (build123d,
trimesh, matplotlib) are imported only by the command that needs them.

Exit status: 0 success, 2 bad input or a failed solve or build (one line on stderr naming the
key, flag or file), 3 the checked set interferes (``check``, ``run``), 130 interrupted
(SIGINT, Ctrl-C), 143 terminated (SIGTERM). An interrupted or terminated command leaves its
output root as it was (:mod:`gearcad.files.outputs`).
"""

from __future__ import annotations

import argparse
import importlib
import math
import signal
import sys
import threading

from gearcad.core.errors import BuildError, DesignError, GearcadError, SolveError

# failure tags, written to $GEARCAD_STATUS_FILE if set (the family runner reads them)
TAGS = ((DesignError, "INVALID_INPUT"), (SolveError, "SOLVE_FAILED"), (BuildError, "NOT_SOLID"))

COMMANDS = {
    "analyze": ("gearcad.cli.analyze", "conjugate analysis of one design: summary, JSON, plot"),
    "build": ("gearcad.cli.build", "solids of one design: STEP, STL, DXF and design.json"),
    "check": ("gearcad.cli.check", "meshing checks: clearance map, backlash, coning, the mesh "
                                   "check of the built parts, report"),
    "run": ("gearcad.cli.run", "the main job: analysis, solids and checks into <out>/<name>/"),
    "design": ("gearcad.cli.design", "tooth synthesis: a meshing double-arc tooth for a size, "
                                     "ratio and lobe count"),
    "family": ("gearcad.cli.family", "a whole gear family from a family template, in parallel"),
    "sensitivity": ("gearcad.cli.sensitivity", "how the CS flank moves with the tooth tolerances"),
    "load": ("gearcad.cli.load", "loaded behaviour: stiffness, lost motion, efficiency, FS "
                                 "stress and fatigue"),
    "render": ("gearcad.cli.render", "a shaded PNG of STL, STEP or glTF files (documentation, "
                                     "quick looks)"),
}

#: optional layers: a command that needs one that is missing says which, in one line
OPTIONAL = {"build123d", "OCP", "ezdxf", "trimesh", "fcl", "manifold3d", "shapely", "rtree",
            "matplotlib", "cadquery", "dask", "distributed"}

EPILOG = ("Units: mm and rad inside; degrees only where a key or flag says so (_deg, --elev, "
          "--azim). Exit status: 0 done, 2 bad input or failed solve/build (one line on "
          "stderr), 3 the checked set interferes (check, run), 130 interrupted, 143 "
          "terminated. Templates: see templates/ and docs/guide.md.")

#: the longest error line printed (a message quoting a hostile value stays readable)
MAX_MESSAGE = 400

#: what every error line starts with, whatever failed (a flag, a key, a file, a missing package)
ERROR_PREFIX = "gearcad: error: "


def error_line(message) -> str:
    """The one line an error is reported in on stderr."""
    return ERROR_PREFIX + one_line(message)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a default only where there is one: not for flags (``store_true``) nor for
    options whose default is "not given" (None: the template's key or a derived value,
    which the help text names)."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or action.nargs == 0:
            return action.help
        return super()._get_help_string(action)


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: unwound like Ctrl-C, so every writer cleans up, then exit 143."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad flag in one line (no usage block), exit 2."""

    def error(self, message):
        command = " ".join(self.prog.split()[1:])     # "check" in "gearcad check"
        self.exit(2, error_line(f"{command}: {message}" if command else message) + "\n")


def one_line(text) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


# -- argparse types for numeric flags: a bad value is reported under the flag's own name
# (``argument --angles: 1 is below the least allowed, 3``) before any work starts


def count(lo: int, hi: int | None = None):
    """An integer in [lo, hi] (hi None: no upper limit)."""

    def parse(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{v} is below the least allowed, {lo}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"{v} is above the most allowed, {hi}")
        return v

    parse.__name__ = "integer"
    return parse


def number(lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    """A finite number in [lo, hi] ((lo, hi] with ``lo_open``; None: no limit)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise argparse.ArgumentTypeError(f"{v:g}: must be {'>' if lo_open else '>='} {lo:g}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"{v:g}: must be <= {hi:g}")
        return v

    parse.__name__ = "number"
    return parse


def positive(text: str) -> float:
    """A finite number > 0."""
    return number(0.0, lo_open=True)(text)


positive.__name__ = "number"


def add_pipeline_arguments(p: argparse.ArgumentParser, angles_default: int | None = 181) -> None:
    """The main-job options that ``run`` and ``family`` share. ``angles_default`` None: the
    template's ``[check] angles`` decides (``run``)."""
    p.add_argument("--principle", choices=("exact", "approximate"), default="exact",
                   help="principle of the CS design (the checks always move the FS exactly)")
    p.add_argument("--samples", type=count(11, 200000), default=1001, metavar="N",
                   help="profile samples along the arc length s")
    p.add_argument("--formats", default="step,stl,dxf",
                   help="solid export formats, comma-separated subset of step,stl,dxf")
    p.add_argument("--angles", type=count(3, 100000), default=angles_default, metavar="N",
                   help="WG angles per lobe in the 2D sweep" + (
                       " (template [check] angles, else 181)" if angles_default is None else ""))
    p.add_argument("--no-3d", action="store_true",
                   help="skip the mesh check of the built parts (the 2D engine judges alone)")
    p.add_argument("--skip-build", action="store_true", help="no solids")
    p.add_argument("--skip-check", action="store_true", help="no meshing checks")
    p.add_argument("--skip-load", action="store_true",
                   help="no loaded behaviour (stiffness, efficiency, FS stress) in the report")


def _on_sigterm(signum, frame):
    raise Terminated()


def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _v

    try:
        return _v("gearcad")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked (reading the package
    metadata costs a noticeable share of a command's start)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"gearcad {version()}")
        parser.exit()


def _parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command; with ``only``, the modules of the other commands are not
    imported (their subparsers carry the help line only), so that a command loads only what
    it needs."""
    p = _Parser(
        prog="gearcad", epilog=EPILOG,
        description="gearcad: harmonic drive gears with double-circular-arc teeth: exact "
                    "conjugate CS tooth, solids, meshing checks.",
        formatter_class=HelpFormatter)
    p.add_argument("--version", action=_Version, nargs=0,
                   help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           title="commands", parser_class=_Parser)
    for name, (module, helptext) in COMMANDS.items():
        sp = sub.add_parser(name, help=helptext, description=helptext, epilog=EPILOG,
                            formatter_class=HelpFormatter)
        if only is not None and name != only:
            continue
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:  # an optional layer is not installed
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
    given = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in given if not a.startswith("-")), None)
    parser = _parser(command if command in COMMANDS else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:   # a bad flag (one line already printed), --help, --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if getattr(args, "_missing_dep", None):
        print(error_line(f"{args.command} needs the package {args._missing_dep!r}; "
                         f"install with: pip install 'gearcad[all]'"), file=sys.stderr)
        return 2
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    try:
        return _run(args)
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


def console() -> None:
    """The ``gearcad`` executable: :func:`main`, then the process ends at once with its exit
    status. As in a normal exit, thread pools are stopped and threads that are not daemons
    joined, the exit handlers run (``atexit``: child processes, pools and temporary folders are
    closed) and output is flushed; what is skipped is the interpreter's own teardown, freeing
    every module and object one by one, which with numpy, scipy and matplotlib loaded takes
    longer than some commands' work. Called in a process of its own only: it never returns."""
    import atexit
    import os

    code = main()
    try:
        shutdown = getattr(threading, "_shutdown", None)
        if shutdown is not None and threading.current_thread() is threading.main_thread():
            # what the interpreter does first at exit: thread pools are told to stop (their
            # workers wait for work otherwise), then every thread that is not a daemon joined
            shutdown()
        else:
            for t in threading.enumerate():
                if t is not threading.current_thread() and not t.daemon:
                    t.join()
        atexit._run_exitfuncs()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):   # a closed or broken pipe: nothing left to say
                pass
    finally:
        os._exit(code if isinstance(code, int) else 1)


def _run(args) -> int:
    try:
        return int(args._run(args) or 0)
    except GearcadError as exc:
        print(error_line(exc), file=sys.stderr)
        _write_status(exc)
        return 2
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in OPTIONAL:
            raise
        print(error_line(f"{args.command} needs the package {exc.name!r}; install with: "
                         f"pip install 'gearcad[all]'"), file=sys.stderr)
        return 2
    except Terminated:
        print("gearcad: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("gearcad: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (head, less)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:   # the system refused a read or a write: permissions, disk full
        where = f" {exc.filename!r}:" if exc.filename else ""
        print(error_line(f"{where.strip()} {exc.strerror or exc}".strip()), file=sys.stderr)
        return 2
