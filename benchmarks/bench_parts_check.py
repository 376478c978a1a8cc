"""Time the mesh check of the built parts (gearcad.checks.parts_check) at its defaults on the
reference design and on the three-lobe design (lobes = 3, z2 = 163), and print the minimum
clearance per section beside the 2D engine's (with the coning stage).

    PYTHONPATH=. python benchmarks/bench_parts_check.py
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from gearcad.checks.coning import coning_check
    from gearcad.checks.parts_check import check_parts
    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims

    ref = load_design(ROOT / "templates" / "hd20-i80-reference.toml")
    for d in (ref, dataclasses.replace(ref, name="three-lobe", lobes=3, z2=163)):
        a = analyze(d)
        dims = part_dims(d, a)
        fs = P.Flexspline(a, dims.flexspline)
        cs = P.CircularSpline(a, dims.circular_spline)
        t = time.perf_counter()
        r = check_parts(a, fs, cs)
        wall = time.perf_counter() - t
        two_d = coning_check(d, a.profile, a.cs, r.factors, backlash_teeth=1)
        print(f"{d.name}: mesh check {wall:.2f} s ({r.timings}), band {r.band * 1e3:.4f} um")
        for s, row in zip(r.section_summary(), two_d):
            print(f"  {s['section']:>6} z = {s['z']:.3f} mm  w0 x {s['factor']:.4f}:  "
                  f"2D {row['min_clearance'] * 1e3:+8.3f} um   mesh "
                  f"{s['min_clearance'] * 1e3:+8.3f} um  (tooth {s['worst_tooth']}, "
                  f"{s['worst_flank']})")
        print("  " + r.sentence())


if __name__ == "__main__":
    main()
