"""Benchmark: the meshing checks of the reference design .

1. The full exact 2D sweep, 160 teeth x 181 WG angles x both flanks (57,920 signed
   clearances), against a baseline in the same process: a plain Python loop over teeth, angles
   and flanks that places the FS side as a shapely LineString (chord 0.1 um) and takes
   shapely's distance to the CS outline and its intersection test (the sign). The baseline runs
   on a random subset of the pairs and is scaled to the full count (printed as such).
2. The 3D trimesh/fcl check at the default tessellation and default angle count.

    python benchmarks/bench_check.py [--repeats 5] [--baseline-pairs 400] [--no-3d]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from gearcad.core.analysis import analyze
from gearcad.checks.clearance import ClearanceEngine, cs_window, fs_right_side, sweep, tooth_phi, \
    wg_angles
from gearcad.files.templates import load_design
from gearcad.core.geometry2d import chain_points
from gearcad.core.kinematics import make_kinematics

REFERENCE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"


def baseline(engine, pairs, chord=1e-4):
    """Per (tooth, angle, flank): shapely distance and intersection of the placed FS side."""
    from shapely.geometry import LineString, Polygon

    side = chain_points(fs_right_side(engine.profile), chord)
    side = np.vstack([side, fs_right_side(engine.profile)[-1].end])
    win = chain_points(cs_window(engine.cs), chord)
    far = np.array([[win[-1, 0], win[-1, 1] + 1.0], [win[0, 0], win[0, 1] + 1.0]])
    cs_poly = Polygon(np.vstack([win, far]))
    cs_line = LineString(win)
    out = []
    for phi, flank in pairs:
        p = phi if flank == 0 else -phi          # left flank = mirrored right flank at -phi
        pose = engine.kin.pose_at_phi(engine.reduce(p))
        pts = pose.place(side)[:, 0, :]
        fs = LineString(pts)
        d = fs.distance(cs_line)
        if fs.intersects(cs_poly) and not fs.touches(cs_poly):
            d = -fs.intersection(cs_poly).hausdorff_distance(cs_line) if d == 0 else -d
        out.append(d)
    return np.array(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-pairs", type=int, default=400)
    ap.add_argument("--no-3d", action="store_true")
    args = ap.parse_args(argv)

    design = load_design(REFERENCE)
    a = analyze(design, "exact")
    engine = ClearanceEngine(a.profile, a.cs, make_kinematics(design, "exact"))
    sweep(engine, 11)                                    # warm-up
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        sw = sweep(engine, 181)
        times.append(time.perf_counter() - t)
    n_pairs = sw.right.size * 2
    t_fast = statistics.median(times)
    print(f"2D sweep: {sw.right.shape[0]} teeth x {sw.right.shape[1]} angles x 2 flanks = "
          f"{n_pairs} clearances: median {t_fast:.3f} s over {args.repeats} runs "
          f"(min {min(times):.3f} s)")

    rng = np.random.default_rng(4)
    phi = engine.reduce(tooth_phi(design, np.arange(design.z1), wg_angles(design, 181))).ravel()
    pick = rng.choice(phi.size * 2, size=args.baseline_pairs, replace=False)
    pairs = [(phi[k % phi.size], k // phi.size) for k in pick]
    t = time.perf_counter()
    base = baseline(engine, pairs)
    t_base = time.perf_counter() - t
    scaled = t_base / len(pairs) * n_pairs
    ref = np.where(np.array([f for _, f in pairs]) == 0, sw.right.ravel()[pick % phi.size],
                   sw.left.ravel()[pick % phi.size])
    clear = (base > 0) & (ref > 0)
    print(f"baseline (shapely, plain loop): {len(pairs)} pairs in {t_base:.2f} s -> scaled to "
          f"{n_pairs} pairs: {scaled:.1f} s")
    print(f"speed-up: {scaled / t_fast:.0f}x; |shapely - exact| on clear pairs: max "
          f"{np.abs(base - ref)[clear].max() * 1e3:.4f} um (polyline chord 0.1 um)")

    if not args.no_3d:
        from gearcad.checks.pipeline import DEFAULTS
        from gearcad.checks.interference_3d import check_3d

        t = time.perf_counter()
        r = check_3d(engine, angles=DEFAULTS["angles_3d"], tol=DEFAULTS["tessellation"])
        t3 = time.perf_counter() - t
        print(f"3D check: {r['pairs']} tooth placements x 2 flanks at chord "
              f"{r['tolerance'] * 1e3:g} um ({r['faces'].get('cs_ring', r['faces'].get('cs_piece'))} CS faces): {t3:.1f} s "
              f"(mesh build {r['mesh_time_s']:.2f} s); {r['collisions_3d']} collisions, "
              f"{len(r['disagreements'])} disagreements, {r['unexplained']} unexplained, "
              f"max |3D-2D| clear {r['max_clear_deviation'] * 1e3:.4f} um")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
