"""Build-time benchmark of the toothed solids .

    python benchmarks/bench_solids.py [--repeat N] [--no-full]

- FS toothed rim, 160 teeth (gearcad ``FlexsplineRim``: outline check, one wire, one face,
  one prism, kernel validity check) against py_gearworks ``SpurGear(number_of_teeth=160,
  module=0.3175)``;
- CS ring, 162 teeth (gearcad ``CircularSpline``, with outer diameter and 12 bolt holes)
  against py_gearworks ``SpurRingGear(number_of_teeth=162, module=0.3175)``;
  both py_gearworks gears with the same face width, built in the same process
  (``build_part()``); py_gearworks is a benchmark-only dependency (``pip install
  py_gearworks``; it needs only build123d, which gearcad already uses);
- the whole reference build with all exports (analysis + ``build_all``), aim < 10 s.

Prints medians and the ratio gearcad / py_gearworks (aim: <= 1.0).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-full", action="store_true", help="skip the full reference build")
    args = ap.parse_args(argv)

    from gearcad.core.analysis import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids.build import build_all
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline, FlexsplineRim

    design = load_design(REFERENCE)
    analysis = analyze(design)
    dims = part_dims(design, analysis)
    b = dims.flexspline.face_width
    rows = []
    # with check: the kernel validity check (BRepCheck_Analyzer, what is_valid runs) and the
    # volume, as gearcad always does; without: the construction alone, as py_gearworks'
    # build_part() (which checks nothing)
    ours_fs = median_time(lambda: FlexsplineRim(analysis, dims.flexspline), args.repeat)
    ours_cs = median_time(lambda: CircularSpline(analysis, dims.circular_spline), args.repeat)
    bare_fs = median_time(lambda: FlexsplineRim(analysis, dims.flexspline, check=False),
                          args.repeat)
    bare_cs = median_time(lambda: CircularSpline(analysis, dims.circular_spline, check=False),
                          args.repeat)
    try:
        import py_gearworks as pg
    except ImportError:
        pg = None
        print("py_gearworks not installed: pip install py_gearworks (comparison skipped)")
    if pg is not None:
        theirs_fs = median_time(lambda: pg.SpurGear(number_of_teeth=160, module=0.3175,
                                                    height=b).build_part(), args.repeat)
        theirs_cs = median_time(lambda: pg.SpurRingGear(number_of_teeth=162, module=0.3175,
                                                        height=b).build_part(), args.repeat)
    else:
        theirs_fs = theirs_cs = float("nan")
    rows.append(("FS rim 160 (+ is_valid check)", ours_fs, "SpurGear(160, m=0.3175)", theirs_fs))
    rows.append(("FS rim 160 (construction only)", bare_fs, "SpurGear(160, m=0.3175)",
                 theirs_fs))
    rows.append(("CS ring 162 (+ is_valid check)", ours_cs, "SpurRingGear(162, m=0.3175)",
                 theirs_cs))
    rows.append(("CS ring 162 (construction only)", bare_cs, "SpurRingGear(162, m=0.3175)",
                 theirs_cs))
    print(f"median of {args.repeat}, seconds")
    print(f"{'gearcad':32s} {'s':>7s}   {'py_gearworks':30s} {'s':>7s}  ratio")
    for name, ours, other, theirs in rows:
        print(f"{name:32s} {ours:7.3f}   {other:30s} {theirs:7.3f}  {ours / theirs:5.2f}")
    if not args.no_full:
        def full():
            with tempfile.TemporaryDirectory() as tmp:
                d = load_design(REFERENCE)
                a = analyze(d)
                build_all(d, a, Path(tmp) / d.name, progress=None)
        t_full = median_time(full, max(1, min(args.repeat, 2)))
        print(f"{'reference build, all exports':32s} {t_full:7.3f}   (analysis + solids + "
              f"STEP x4 + STL x4 + DXF + JSON; aim < 10 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
