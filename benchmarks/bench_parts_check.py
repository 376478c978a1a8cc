"""Time the mesh check of the built parts (gearcad.checks.parts_check) at its defaults on the
reference design (with its tooth modification), on the published design and on the three-lobe
design (the published one with lobes = 3, z2 = 163), print the minimum
clearance per section beside the 2D engine's (with the coning stage), and the agreement of
the nominal section (coning off) with the 2D engine on the 16 brute-force designs
(``corner_designs() + random_designs(4, seed=21)`` of tests/designs.py): the two minima, the
largest difference of a flank's clearance at the positions where that flank is within
``NEAR`` of contact, and the band.

    PYTHONPATH=. python benchmarks/bench_parts_check.py [--agreement-only | --timing-only]
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

#: mm: a flank is near contact where the 2D engine's clearance is below this
NEAR = 0.02


def agreement(a, fs, cs, angles: int = 7) -> dict:
    """Mesh check (one nominal section, coning off) against the 2D engine."""
    import numpy as np

    from gearcad.checks.clearance import ClearanceEngine
    from gearcad.checks.parts_check import check_parts
    from gearcad.core.kinematics import make_kinematics

    r = check_parts(a, fs, cs, levels=1, angles=angles, coning=False)
    eng = ClearanceEngine(a.profile, a.cs, make_kinematics(a.design, "exact"))
    cr, cl = eng.clearance(r.phi)
    dev = 0.0
    for mesh, two_d in ((r.right[0], cr), (r.left[0], cl)):
        near = two_d < NEAR
        if near.any():
            dev = max(dev, float(np.abs(mesh - two_d)[near].max()))
    return {"two_d": float(min(cr.min(), cl.min())), "mesh": r.min_clearance[0], "dev": dev,
            "band": r.band, "time_s": r.time_s}


def build(a, rim_only: bool = False):
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims

    dims = part_dims(a.design, a)
    fs = (P.FlexsplineRim(a, dims.flexspline, check=False) if rim_only
          else P.Flexspline(a, dims.flexspline))
    return fs, P.CircularSpline(a, dims.circular_spline)


def coning_2d(a, factors):
    """The 2D engine's coning stage at ``factors`` (each end section's own modified tooth
    where the design carries a tooth modification, as the check pipeline does)."""
    from gearcad.checks.axial import section_engine
    from gearcad.checks.coning import coning_check
    from gearcad.core.modification import section_profile

    d, mod, engines = a.design, a.modification, None
    if mod is not None and mod.any:
        b = mod.face_width
        engines = [section_engine(d, a.cs, section_profile(d, mod, float(mod.zeta(z))), f)
                   for z, f in zip((0.0, mod.nominal_z, b), factors)]
    return coning_check(d, a.profile, a.cs, factors, backlash_teeth=1, engines=engines)


def timing() -> None:
    from gearcad.api import analyze
    from gearcad.checks.parts_check import check_parts
    from gearcad.files.templates import load_design

    published = load_design(ROOT / "templates" / "hd20-i80-published.toml")
    modified = load_design(ROOT / "templates" / "hd20-i80-reference.toml")
    for d in (modified, published,
              dataclasses.replace(published, name="three-lobe", lobes=3, z2=163)):
        a = analyze(d)
        fs, cs = build(a)
        t = time.perf_counter()
        r = check_parts(a, fs, cs)
        wall = time.perf_counter() - t
        two_d = coning_2d(a, r.factors)
        print(f"{d.name}: mesh check {wall:.2f} s ({r.timings}), band {r.band * 1e3:.4f} um")
        for s, row in zip(r.section_summary(), two_d):
            print(f"  {s['section']:>6} z = {s['z']:.3f} mm  w0 x {s['factor']:.4f}:  "
                  f"2D {row['min_clearance'] * 1e3:+8.3f} um   mesh "
                  f"{s['min_clearance'] * 1e3:+8.3f} um  (tooth {s['worst_tooth']}, "
                  f"{s['worst_flank']})")
        print("  " + r.sentence())


def agreement_table() -> None:
    from designs import corner_designs, random_designs

    from gearcad.core.analysis import analyze

    print(f"nominal section, coning off, 7 WG angles; near contact: flank clearance < "
          f"{NEAR * 1e3:.0f} um")
    print(f"{'design':>12} {'2D min um':>10} {'mesh min um':>12} {'max dev um':>11} "
          f"{'band um':>8} {'ok':>3}")
    for d in corner_designs() + random_designs(4, seed=21):
        a = analyze(d, "exact", "envelope", 301)
        g = agreement(a, *build(a, rim_only=True))
        ok = g["dev"] <= g["band"] and abs(g["mesh"] - g["two_d"]) <= g["band"]
        print(f"{d.name:>12} {g['two_d'] * 1e3:+10.4f} {g['mesh'] * 1e3:+12.4f} "
              f"{g['dev'] * 1e3:11.4f} {g['band'] * 1e3:8.4f} {'yes' if ok else 'NO':>3}")


if __name__ == "__main__":
    if "--agreement-only" not in sys.argv:
        timing()
    if "--timing-only" not in sys.argv:
        agreement_table()
