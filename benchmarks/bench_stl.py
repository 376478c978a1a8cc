"""STL export of the reference parts: the mesher's tessellation of every face (``strips=False``)
against the direct strips of the arc faces (``strips=True``, the default), in the same process.

    python benchmarks/bench_stl.py [--repeat N] [--template PATH]

The parts (flexspline, circular spline, wave generator cam of ``templates/hd20-i80-reference.
toml``) are built once; each part is then exported both ways, alternately, ``--repeat`` times.
Prints per part and way the median CPU time (process time: the mesher runs on all cores, and
the machine may be shared) and wall time, the triangle count, whether the mesh is watertight
with consistent winding, its volume against the B-rep's, and the ratio old / new of the CPU
time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-reference.toml"


def build(template: Path):
    """(parts {name: (build123d part, band or None)}) of the template."""
    from gearcad.api import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids import parts as P
    from gearcad.solids.build import fs_band
    from gearcad.solids.dims import part_dims

    design = load_design(template)
    a = analyze(design)
    dims = part_dims(design, a)
    built = P.build_parts(a, dims)
    cs = dims.circular_spline
    return {"flexspline": (built["flexspline"], fs_band(built["flexspline"], dims)),
            "circular_spline": (built["circular_spline"], (cs.r_tip - 1e-6, cs.r_root + 1e-6)),
            "wave_generator": (built["wave_generator"].cam, None)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--template", type=Path, default=REFERENCE)
    args = ap.parse_args(argv)

    import trimesh

    from gearcad.solids.export import export_stl

    t = time.perf_counter()
    parts = build(args.template)
    print(f"parts of {args.template.name} built in {time.perf_counter() - t:.1f} s")
    print(f"{'part':<16} {'way':<7} {'cpu s':>6} {'wall s':>6} {'triangles':>9} "
          f"{'watertight':>10} {'dV/V':>9}")
    total = {False: 0.0, True: 0.0}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (part, band) in parts.items():
            cpu, wall = {False: [], True: []}, {False: [], True: []}
            for _ in range(args.repeat):
                for strips in (False, True):
                    path = Path(tmp) / f"{name}-{strips}.stl"
                    c, w = time.process_time(), time.perf_counter()
                    export_stl(part, path, band, strips=strips)
                    cpu[strips].append(time.process_time() - c)
                    wall[strips].append(time.perf_counter() - w)
            for strips in (False, True):
                m = trimesh.load(Path(tmp) / f"{name}-{strips}.stl")
                ok = m.is_watertight and m.is_winding_consistent
                dv = (m.volume - part.volume) / part.volume
                c = statistics.median(cpu[strips])
                total[strips] += c
                print(f"{name:<16} {'strips' if strips else 'mesher':<7} {c:6.2f} "
                      f"{statistics.median(wall[strips]):6.2f} {len(m.faces):9d} "
                      f"{'yes' if ok else 'NO':>10} {dv:9.1e}")
            print(f"{'':<16} ratio   {statistics.median(cpu[False]) / statistics.median(cpu[True]):6.2f}")
    print(f"{'all three':<16} cpu s mesher {total[False]:.2f}, strips {total[True]:.2f}, ratio "
          f"{total[False] / total[True]:.2f}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
