"""Benchmark: the exact conjugate solve of the reference design (>= 1000 profile samples).

gearcad's solve (one scan matrix for all samples, every bracket refined together) against a
baseline in the same process that solves each sample on its own: scan the same grid for sign
changes, then ``scipy.optimize.brentq`` per bracket, with the same model functions (the same
kinematics and meshing equation). Prints both medians, their ratio, and the full analysis
time (roots + contact test + CS flank fit) for reference.

    python benchmarks/bench_conjugate.py [--samples 1001] [--repeats 30]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from gearcad.core.analysis import analyze
from gearcad.core.conjugate import DEFAULT_SCAN, _scan_grid, solve_roots
from gearcad.files.templates import load_design
from gearcad.core.kinematics import make_kinematics
from gearcad.core.meshing_equation import envelope_equation
from gearcad.core.profile import ToothProfile

REFERENCE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"


def baseline(design, profile, s, cells=DEFAULT_SCAN):
    """Per sample: meshing function on the grid, sign changes, brentq on each bracket."""
    kin = make_kinematics(design, "exact")
    grid = _scan_grid(kin, cells)
    roots = []
    for si in s:
        r1, t1, _, _, _ = profile.evaluate(np.array([si]))
        x1, y1, tx, ty = r1[0, 0], r1[0, 1], t1[0, 0], t1[0, 1]

        def f(t):
            p = kin.pose(t)
            return envelope_equation(x1, y1, tx, ty, p.psi, p.psi_t, p.o2_t[0], p.o2_t[1])

        vals = f(grid)
        for k in np.flatnonzero(np.signbit(vals[1:]) != np.signbit(vals[:-1])):
            roots.append(brentq(lambda t: float(f(np.array([t]))[0]), grid[k], grid[k + 1],
                                xtol=1e-14, rtol=8.9e-16))
    return np.array(roots)


def fast(design, profile, s):
    kin = make_kinematics(design, "exact")
    return solve_roots(design, profile, s, "exact", kin=kin)


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1001)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--baseline-repeats", type=int, default=3)
    args = ap.parse_args(argv)
    design = load_design(REFERENCE)
    profile = ToothProfile.from_design(design)
    s = profile.samples(args.samples)
    fast(design, profile, s)  # warm-up
    t_fast, r = median_time(lambda: fast(design, profile, s), args.repeats)
    t_base, rb = median_time(lambda: baseline(design, profile, s), args.baseline_repeats)
    assert len(rb) == len(r), (len(rb), len(r))
    agree = np.max(np.abs(np.sort(rb) - np.sort(r.t)))
    t_full, _ = median_time(lambda: analyze(design, "exact", "envelope", args.samples), 5)
    print(f"exact conjugate solve, reference design, {args.samples} samples, {len(r)} roots")
    print(f"  gearcad (vectorised)  median {t_fast * 1e3:8.2f} ms   ({args.repeats} runs)")
    print(f"  baseline (per sample) median {t_base * 1e3:8.1f} ms   ({args.baseline_repeats} runs)")
    print(f"  speed-up              {t_base / t_fast:8.1f} x")
    print(f"  roots agree to        {agree:.1e} rad")
    print(f"  full analysis (roots + contact test + CS fit) median {t_full * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
