"""Benchmark of the conjugate analysis of the reference design: before and after, one run.

    python benchmarks/bench_analysis.py [--repeat 5] [--before REV]

``--before`` names the git revision to compare with (default: where this branch left
``main``); its ``gearcad`` package is unpacked into a temporary folder. Printed, each with the
aim where there is one:

1. In this process: the contact test (``max_depth`` of REV, loaded from git beside the
   current modules, against the current ``contact_test``, compiled and numpy), and the
   exhaustive search for scale.
2. In fresh processes, REV and the current tree interleaved: ``import gearcad``, the first
   analysis after the imports (which now include neither scipy.optimize nor numba: both load
   on first use), imports and first analysis together, the warm analysis (roots, contact test, fits), one synthesis
   evaluation (the analysis plus a 2D sweep at 61 WG angles), and ``gearcad analyze`` as a
   whole process.
3. The compiled kernel's cold cost: the first contact test in a fresh process with numba's
   cache warm and with it empty.

Every figure is a median; wall time and CPU time (user + system) are both shown, as the machine
may be shared. Ratios compare numbers of the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"

PROBE = """
import json, sys, time
def now():
    return time.perf_counter(), time.process_time()
w0, c0 = now()
import gearcad
w1, c1 = now()
from gearcad.core.analysis import analyze
try:
    from gearcad.files.templates import load_design
except ImportError:                          # an older tree (the baseline)
    from gearcad.core.design import load_design
from gearcad.checks.clearance import ClearanceEngine, sweep
d = load_design(sys.argv[1])
w2, c2 = now()
a = analyze(d)
w3, c3 = now()
def timed(fn, n):
    ws, cs = [], []
    for _ in range(n):
        w, c = now(); fn(); w_, c_ = now()
        ws.append(w_ - w); cs.append(c_ - c)
    return sorted(ws)[n // 2], sorted(cs)[n // 2]
def synthesis():
    b = analyze(d)
    sweep(ClearanceEngine(b.profile, b.cs, b.kinematics), 61)
n = int(sys.argv[2])
warm = timed(lambda: analyze(d), n)
syn = timed(synthesis, max(n // 2, 1))
print(json.dumps({"import": (w1 - w0, c1 - c0), "first": (w3 - w2, c3 - c2), "warm": warm,
                  "synthesis": syn, "to_first": (w3 - w0, c3 - c0)}))
"""

FIRST_CONTACT = """
import sys, time
from gearcad.core.analysis import analyze
try:
    from gearcad.files.templates import load_design
except ImportError:                          # an older tree (the baseline)
    from gearcad.core.design import load_design
d = load_design(sys.argv[1])
w, c = time.perf_counter(), time.process_time()
analyze(d)
print(time.perf_counter() - w, time.process_time() - c)
"""


def median(xs):
    return statistics.median(xs)


def unpack(rev: str, into: Path) -> Path:
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "gearcad"], check=True,
                         capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    return into


def old_conjugate(rev: str):
    """The contact test module of ``rev``, loaded beside the current package."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:gearcad/core/conjugate.py"],
                         check=True, capture_output=True, text=True).stdout
    mod = types.ModuleType("conjugate_before")
    sys.modules[mod.__name__] = mod          # dataclasses look their module up there
    exec(compile(src, "conjugate_before.py", "exec"), mod.__dict__)
    return mod


def run_probe(tree: Path, repeat: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", PROBE, str(REFERENCE), str(repeat)], env=env,
                         capture_output=True, text=True, check=True, cwd=tree).stdout
    return json.loads(out.splitlines()[-1])


def run_cli(tree: Path) -> tuple[float, float]:
    import resource

    env = dict(os.environ, PYTHONPATH=str(tree))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gearcad", "analyze", str(REFERENCE)], env=env,
                   capture_output=True, check=True, cwd=tree)
    w = time.perf_counter() - w
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return w, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def timed(fn, repeat):
    ws, cs = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        ws.append(time.perf_counter() - w)
        cs.append(time.process_time() - c)
    return median(ws), median(cs)


def row(label, before, after, aim=None):
    """``before``/``after``: (wall, cpu) seconds."""
    b = f"{before[0] * 1e3:8.1f} ({before[1] * 1e3:6.1f})" if before else " " * 17
    a = f"{after[0] * 1e3:8.1f} ({after[1] * 1e3:6.1f})"
    ratio = f"{before[1] / after[1]:6.1f}x" if before else "       "
    if aim is None:
        verdict = ""
    else:
        verdict = f"aim {aim * 1e3:5.0f} ms: " + ("met" if min(after) <= aim else "not met")
    print(f"{label:<44} {b}  {a}  {ratio}  {verdict}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--before", default=None, help="git revision to compare with")
    args = ap.parse_args(argv)
    rev = args.before or subprocess.run(["git", "-C", str(ROOT), "merge-base", "HEAD", "main"],
                                        check=True, capture_output=True,
                                        text=True).stdout.strip()
    sys.path.insert(0, str(ROOT))
    from gearcad.core import conjugate, kernels
    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design

    d = load_design(REFERENCE)
    a = analyze(d)
    kin, profile, pts = a.kinematics, a.profile, a.roots.xy
    old = old_conjugate(rev)
    print(f"reference design, {len(pts)} roots; before = {rev[:10]}; "
          f"numba {'yes' if kernels.compiled() else 'no'}")
    print(f"{'':<44} {'before ms (cpu)':>17}  {'after ms (cpu)':>17}  {'cpu ratio':>7}")
    print("1. in this process")
    t_old = timed(lambda: old.max_depth(kin, profile, pts), max(args.repeat // 2, 1))
    t_new = timed(lambda: conjugate.contact_test(kin, profile, pts), args.repeat)
    t_np = timed(lambda: conjugate.contact_test(kin, profile, pts, compiled=False),
                 max(args.repeat // 2, 1))
    t_ex = timed(lambda: conjugate.max_depth(kin, profile, pts), args.repeat)
    row("contact test (compiled, decides first)", t_old, t_new)
    row("contact test (numpy, decides first)", t_old, t_np)
    row("all cover depths exact (compiled)", t_old, t_ex)
    ref, _ = old.max_depth(kin, profile, pts)
    new = conjugate.contact_test(kin, profile, pts)
    same = bool((new.covered == (ref > conjugate.COVER_TOL)).all())
    print(f"   same flags as before: {same}; largest depth difference "
          f"{abs(new.depth() - ref).max() * 1e6:.3f} nm")

    print("2. fresh processes (before and after interleaved)")
    with tempfile.TemporaryDirectory() as tmp:
        tree_old = unpack(rev, Path(tmp))
        res = {"before": [], "after": []}
        cli = {"before": [], "after": []}
        for _ in range(max(args.repeat // 2, 2)):
            for key, tree in (("before", tree_old), ("after", ROOT)):
                res[key].append(run_probe(tree, args.repeat))
                cli[key].append(run_cli(tree))

        def med(key, field):
            return tuple(median(r[field][j] for r in res[key]) for j in (0, 1))

        row("import gearcad", med("before", "import"), med("after", "import"), 0.25)
        row("first analysis after the imports", med("before", "first"), med("after", "first"),
            0.10)
        row("  imports and first analysis together", med("before", "to_first"),
            med("after", "to_first"))
        row("warm analysis (roots, contact, fits)", med("before", "warm"), med("after", "warm"),
            0.06)
        row("synthesis evaluation (+ 2D sweep, 61 angles)", med("before", "synthesis"),
            med("after", "synthesis"), 0.15)
        row("gearcad analyze (whole process)",
            tuple(median(c[j] for c in cli["before"]) for j in (0, 1)),
            tuple(median(c[j] for c in cli["after"]) for j in (0, 1)), 0.80)

    if kernels.compiled() is not None:
        print("3. the compiled kernel's cold cost (first analysis in a fresh process)")
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        warm = [tuple(map(float, subprocess.run(
            [sys.executable, "-c", FIRST_CONTACT, str(REFERENCE)], env=env, capture_output=True,
            text=True, check=True).stdout.split())) for _ in range(3)]
        with tempfile.TemporaryDirectory() as cache:
            env_cold = dict(env, NUMBA_CACHE_DIR=cache)
            cold = tuple(map(float, subprocess.run(
                [sys.executable, "-c", FIRST_CONTACT, str(REFERENCE)], env=env_cold,
                capture_output=True, text=True, check=True).stdout.split()))
        pure = tuple(map(float, subprocess.run(
            [sys.executable, "-c", FIRST_CONTACT, str(REFERENCE)],
            env=dict(env, GEARCAD_PURE="1"), capture_output=True, text=True,
            check=True).stdout.split()))
        row("cache warm (numba import and load)", None,
            (median(w[0] for w in warm), median(w[1] for w in warm)))
        row("cache empty (compiles the kernels)", None, cold)
        row("without numba (GEARCAD_PURE=1)", None, pure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
