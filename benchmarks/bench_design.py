"""Benchmark of one tooth synthesis: size 20, ratio 100, two lobes, at the default budget.

    python benchmarks/bench_design.py [--jobs 2] [--size 20] [--ratio 100] [--lobes 2]

The aim: within 3 minutes on 2 cores, the search and the full re-check of the written
template together. Prints the objective, the evaluations, why the search stopped, the wall
time and the verdict of the re-check.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

AIM_S = 180.0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--size", type=float, default=20)
    p.add_argument("--ratio", type=float, default=100)
    p.add_argument("--lobes", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    import gearcad

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        r = gearcad.design(size=a.size, ratio=a.ratio, lobes=a.lobes, jobs=a.jobs, seed=a.seed,
                           out=Path(tmp) / "bench.toml")
        wall = time.perf_counter() - t0
    print(f"size {a.size:g} ratio {a.ratio:g} lobes {a.lobes}, {a.jobs} jobs: objective "
          f"{r.objective:.6g} ({', '.join(f'{k} {v:.4g}' for k, v in r.terms.items())}), "
          f"{r.evaluations} evaluations, {r.stopped}; re-check {r.verdict} (claimed "
          f"{r.claimed}); min mesh slack {r.slacks.get('mesh', float('nan')) * 1e3:+.4f} um")
    print(f"wall {wall:.1f} s (search {r.seconds:.1f} s), aim {AIM_S:.0f} s: "
          + ("met" if wall <= AIM_S else "MISSED"))
    return 0 if wall <= AIM_S and r.meshes else 1


if __name__ == "__main__":
    sys.exit(main())
