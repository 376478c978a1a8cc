"""Benchmark: the automatic axial law (``[modification] axial = "auto"``) of the reference
template, the fast solve against the plain one in the same process.

- plain: every evaluation is a full :func:`gearcad.checks.axial.section_clearance` (a fresh
  engine and a sweep of every tooth class at every WG angle, both sides): the nominal section,
  the secant steps of each end face and the inner levels;
- fast (the default of :func:`gearcad.checks.axial.auto_law`): the sections of one coning
  factor share their poses (:class:`~gearcad.checks.axial.SectionSweep`, each pose once for
  both sides), and the secant steps evaluate only the poses that can hold the minimum
  (:class:`~gearcad.checks.axial.PoseBounds`), every end shift accepted by a full sweep.

The two runs alternate (``--repeats`` each); the medians, their ratio, the laws of both and
their difference are printed. ``--three-lobe`` adds the three-lobe design of the tests
(61 WG angles).

    python benchmarks/bench_axial.py [--repeats 3] [--three-lobe]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-reference.toml"


def _cases(three_lobe: bool):
    from gearcad.core.analysis import analyze
    from gearcad.core.design import design_from_dict
    from gearcad.core.modification import modification_of
    from gearcad.files.templates import load_design

    d = load_design(REFERENCE)
    yield "hd20-i80-reference (181 WG angles)", d, analyze(d).cs, modification_of(d), 181
    if three_lobe:
        sys.path.insert(0, str(ROOT / "tests"))
        from designs import make_template

        t = make_template(25, 100, 3, "cosine", 1.0, name="three-lobe")
        t["modification"] = {"axial": "auto", "backlash_allowance": 2.0}
        d3 = design_from_dict(t)
        a3 = analyze(d3, "exact", "envelope", 401)
        yield "three-lobe 25/100 (61 WG angles)", d3, a3.cs, modification_of(d3), 61


def _law_line(got) -> str:
    from gearcad.core.modification import UM

    law = got["law"]
    e = law.end_values
    return (f"front {law.shift_front / UM:+.9f} um/mm ({e['shift_front'] / UM:+.6f} um), "
            f"rear {law.shift_rear / UM:+.9f} um/mm ({e['shift_rear'] / UM:+.6f} um), "
            f"target {got['target'] / UM:.6f} um, {got['evaluations']} evaluations, "
            f"{got['full_sweeps']} full sweeps")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--three-lobe", action="store_true")
    args = ap.parse_args(argv)

    from gearcad.checks.axial import auto_law
    from gearcad.core.modification import UM

    for name, d, cs, mod, angles in _cases(args.three_lobe):
        times = {"plain": [], "fast": []}
        got = {}
        for _ in range(args.repeats):
            for kind in ("plain", "fast"):
                t = time.perf_counter()
                got[kind] = auto_law(d, cs, mod, angles, fast=kind == "fast")
                times[kind].append(time.perf_counter() - t)
        tp, tf = statistics.median(times["plain"]), statistics.median(times["fast"])
        print(name)
        print(f"  plain: {tp:.2f} s   {_law_line(got['plain'])}")
        print(f"  fast:  {tf:.2f} s   {_law_line(got['fast'])}")
        ep, ef = got["plain"]["law"].end_values, got["fast"]["law"].end_values
        dev = max(abs(ef[k] - ep[k]) for k in ("shift_front", "shift_rear"))
        print(f"  speed-up {tp / tf:.1f}x (medians of {args.repeats}); end shifts agree to "
              f"{dev / UM:.3g} um")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
