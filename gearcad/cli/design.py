"""``gearcad design``: a double-arc tooth that meshes, for a size, a ratio and a lobe count."""

from __future__ import annotations

import os
import sys

from gearcad.cli import count, error_line, number, positive


def add_arguments(p) -> None:
    from gearcad.checks.synthesis import OBJECTIVES

    p.add_argument("--size", type=positive, default=None,
                   help="size: pitch diameter in tenths of an inch (20: 2.0 in); with --ratio, "
                        "or neither: the --from template's own gear")
    p.add_argument("--ratio", type=positive, default=None,
                   help="reduction ratio z1 / (z2 - z1); z1 = ratio x lobes")
    p.add_argument("--lobes", type=count(2, 8), default=None,
                   help="WG lobes (z2 - z1); default 2, or the --from template's own")
    p.add_argument("--model", choices=("cosine", "ellipse"), default=None,
                   help="WG deformation model (default: the base template's)")
    p.add_argument("--objective", default="load-sharing",
                   help="one objective or two, comma-separated: " + ", ".join(OBJECTIVES))
    p.add_argument("--margin", type=number(0.0), default=0.0, metavar="UM",
                   help="um: the min clearance over the face width must reach margin - "
                        "tolerance (the backlash allowance of [modification] is raised to it)")
    p.add_argument("--max-fit", type=positive, default=1.0, metavar="UM",
                   help="um: largest fit deviation of the CS arcs from the exact conjugate")
    p.add_argument("--from", dest="base", default=None, metavar="T.toml",
                   help="base template whose tooth is scaled to the module (default: "
                        "templates/hd20-i80-published.toml)")
    p.add_argument("--name", default=None, help="design name (default hd<size>-i<ratio>)")
    p.add_argument("--budget-evals", type=count(1, 10**6), default=480, metavar="N",
                   help="stop after N evaluations")
    p.add_argument("--budget-seconds", type=positive, default=150.0, metavar="S",
                   help="stop after S seconds of search")
    p.add_argument("--seed", type=count(0, 2**32 - 1), default=0, metavar="K",
                   help="random seed: the same seed gives the same template")
    p.add_argument("--jobs", type=count(1, 256), default=None, metavar="J",
                   help="parallel evaluations (default: the machine's cores)")
    p.add_argument("--no-3d", action="store_true",
                   help="re-check the written template without the mesh check of the built "
                        "parts (the 2D engine over the face width only)")
    p.add_argument("--out", required=True, metavar="NEW.toml",
                   help="the template to write (design.csv and design.png beside it)")


class _Bar:
    """Progress of the search: a rich bar with an ETA on a terminal, a line per tenth else."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stdout
        self.live = self.stream.isatty()
        self.last = -1
        self.bar = None

    def __enter__(self):
        if self.live:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self.bar = Progress(TextColumn("[bold]design"), BarColumn(), MofNCompleteColumn(),
                                TextColumn("{task.fields[best]}"), TimeElapsedColumn(),
                                TextColumn("ETA"), TimeRemainingColumn())
            self.bar.start()
            self.task = None
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False

    def __call__(self, p: dict) -> None:
        done, total = p["done"], p["max_evals"]
        # the ETA follows whichever budget runs out first
        frac = max(done / total, p["elapsed"] / p["max_seconds"])
        best = p["best"]
        text = ("best " + (f"{best['objective']:.4g}" if best and best.get("feasible")
                           else "none feasible yet"))
        if self.bar is not None:
            if self.task is None:
                self.task = self.bar.add_task("design", total=1000, best="")
            self.bar.update(self.task, completed=int(1000 * min(frac, 1.0)), best=text)
            return
        tenth = int(10 * frac)
        if tenth > self.last:
            self.last = tenth
            eta = p["elapsed"] * (1 - frac) / frac if frac > 0 else float("nan")
            print(f"  design: {done} evaluations, {p['elapsed']:.0f} s, ETA {eta:.0f} s, {text}",
                  file=self.stream, flush=True)


def run(args) -> int:
    import gearcad
    from gearcad.checks.synthesis import UNDECIDED
    from gearcad.core.errors import DesignError

    objectives = tuple(o.strip() for o in args.objective.split(",") if o.strip())
    if not args.out.endswith(".toml"):
        raise DesignError(f"--out {args.out!r}: the template must end in .toml")
    if (args.size is None) != (args.ratio is None):
        raise DesignError("--size and --ratio: give both, or neither with --from (the "
                          "template's own gear)")
    if args.size is None and args.base is None:
        raise DesignError("--size and --ratio: required without --from")
    jobs = args.jobs or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                            else (os.cpu_count() or 1))
    with _Bar() as bar:
        r = gearcad.design(size=args.size, ratio=args.ratio, lobes=args.lobes, model=args.model,
                           objective=objectives, base=args.base, margin=args.margin * 1e-3,
                           seed=args.seed, budget_evals=args.budget_evals,
                           budget_seconds=args.budget_seconds, jobs=jobs, out=args.out,
                           name=args.name, max_fit=args.max_fit * 1e-3, on_progress=bar,
                           recheck={"run_3d": False} if args.no_3d else None)
    print(f"{r.name}: {r.evaluations} evaluations in {r.seconds:.1f} s; {r.stopped}"
          + (" (the best design so far is written)" if r.budget_ran_out else ""))
    print("objective " + ", ".join(objectives) + f": {r.objective:.6g}")
    for k, v in r.terms.items():
        print(f"  term {k}: {v:.6g}")
    for k, v in r.slacks.items():
        print(f"  slack {k}: {v * 1e3:+.4f} um" + ("" if v >= 0 else "  (violated)"))
    broken = [k for k, v in r.slacks.items() if v < 0]
    if broken:
        print("note: no candidate of the search met every constraint; the best written breaks "
              + ", ".join(broken) + " (a larger budget or other bounds may find one)")
    print(f"re-checked in full from {r.path} in {r.check_seconds:.1f} s: {r.check.verdict_text}")
    print(f"  min clearance {r.check.min_clearance * 1e3:+.4f} um, tolerance "
          f"{r.check.tolerance * 1e3:.4f} um; the search claimed {r.claimed}")
    if r.meshes and not r.margin_kept:
        print(f"note: the margin of {args.margin:g} um is not kept over the whole face width: "
              f"the full check finds {r.check.min_clearance * 1e3:+.3f} um (the search judged "
              "the nominal section)")
    print(f"wrote {r.path}, {r.history_path}, {r.plot_path}, {r.summary_path}")
    if r.claimed == UNDECIDED:
        print("  the search could not decide: its best candidate meets the margin in the nominal "
              "section, but within the guard the end sections may fall either side; the full "
              "check decided")
    if r.verdict != r.claimed and r.claimed != UNDECIDED:
        print(error_line(f"design: the full check says {r.verdict}, the search claimed "
                         f"{r.claimed}"), file=sys.stderr)
        return 3
    return 0 if r.meshes else 3
