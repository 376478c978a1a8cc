"""The exact-spline CS against the fitted-arc CS of the reference, in one process.

    python benchmarks/bench_exact_spline.py [--repeat N]

For each flank kind: the CS ring's build time (median of N), the STL export time at the
default flank tolerance, the CS STL and STEP sizes, the triangle count, the poles per spline
flank and the flank's deviation from the exact conjugate points. The ratios are spline / arcs
(aim: about 1).
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_run import median_time as _median  # noqa: E402 (the benchmarks' one timer)

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids import export as E
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline

    design = load_design(REFERENCE)
    analysis = analyze(design)
    dims = part_dims(design, analysis)
    band = (dims.circular_spline.r_tip - 1e-6, dims.circular_spline.r_root + 1e-6)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind, flag in (("arcs", False), ("spline", True)):
            d = replace(dims.circular_spline, exact_spline=flag)
            t_build, part = _median(lambda: CircularSpline(analysis, d), args.repeat)
            stl = Path(tmp) / f"{kind}.stl"
            step = Path(tmp) / f"{kind}.step"
            t_stl, _ = _median(lambda: E.export_stl(part, stl, band=band), args.repeat)
            t_step, _ = _median(lambda: E.export_step(part, step), args.repeat)
            rows[kind] = {"build s": t_build, "STL s": t_stl, "STEP s": t_step,
                          "STL MB": stl.stat().st_size / 1e6,
                          "STEP MB": step.stat().st_size / 1e6,
                          "triangles": (stl.stat().st_size - 84) // 50}
    cs = analysis.cs
    print(f"spline flank: {len(cs.spline.poles)} poles, {cs.spline_deviation * 1e6:.2f} nm from "
          f"the exact points (fitted arcs: {cs.flank_deviation * 1e6:.1f} nm)")
    print(f"{'measure':12s} {'arcs':>10s} {'spline':>10s} {'ratio':>7s}")
    for key in rows["arcs"]:
        a, s = rows["arcs"][key], rows["spline"][key]
        print(f"{key:12s} {a:10.3f} {s:10.3f} {s / a:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
