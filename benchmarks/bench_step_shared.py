"""Benchmark of the shared geometry records in the STEP part files.

    python benchmarks/bench_step_shared.py [--repeat 3]

Builds the reference's flexspline (the modified tooth, the largest part file) and the
circular spline and wave generator, then writes each as the translator writes it and with each
geometric record written once (``gearcad.solids.step_compact``), in this process, alternately:
file size, records, write time (median), read-back time by OCCT's STEPControl_Reader and by
build123d, and the volume read back by each against the built one.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_run import read_build123d, read_ocp  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from gearcad.api import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims
    from gearcad.solids.export import export_step
    from gearcad.solids.kernel import volume

    a = analyze(load_design(ROOT / "templates" / "hd20-i80-reference.toml"))
    dims = part_dims(a.design, a)
    parts = P.build_parts(a, dims)
    print(f"{'part':<16} {'':<7} {'MB':>6} {'records':>8} {'write s':>8} {'OCCT read s':>11} "
          f"{'b123d read s':>12} {'volume rel':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, part in parts.items():
            built = volume(part.wrapped)
            times = {True: [], False: []}
            for _ in range(args.repeat):
                for shared in (False, True):
                    t = time.perf_counter()
                    export_step(part, Path(tmp) / f"{name}-{shared}.step", shared=shared)
                    times[shared].append(time.perf_counter() - t)
            for shared in (False, True):
                path = Path(tmp) / f"{name}-{shared}.step"
                records = len(re.findall(rb"(?m)^#\d+\s*=", path.read_bytes()))
                t_read = read_ocp(path)
                t_b, vol, valid = read_build123d(path)
                print(f"{name:<16} {'shared' if shared else 'plain':<7} "
                      f"{path.stat().st_size / 1e6:6.2f} {records:8d} "
                      f"{statistics.median(times[shared]):8.2f} {t_read:11.2f} {t_b:12.2f} "
                      f"{abs(vol - built) / built:10.1e}{'' if valid else '  INVALID'}")
            print(f"{'':<16} ratio   write {statistics.median(times[True]) / statistics.median(times[False]):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
