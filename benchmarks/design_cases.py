"""The shipped synthesised designs: `gearcad design` over sizes 14 to 40, ratios 50 to 160
(two lobes) and a three-lobe case, each at the default budget, from the reference template
(its tooth modification: the automatic axial law, a tip relief, and the allowance raised to
the margin), each re-checked in full from its written file (the whole face width and the mesh
check of the built parts).

    python benchmarks/design_cases.py [--jobs 2] [--margin 2] [--out out/design-cases]
                                      [--ship templates/designs] [--only NAME ...]

Each case writes ``OUT/<name>/<name>.toml`` with its ``design.csv``, ``design.png`` and
``synthesis.json``; the template is copied to ``SHIP/<name>.toml``. Prints the table of
docs/synthesis.md (objective, evaluations, search and check time, the smallest clearance over
the face width and the verdict) and writes it as ``OUT/cases.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: (size, ratio, lobes): the corners of the two-lobe range, its middle, and a three-lobe case
CASES = ((14, 50, 2), (14, 160, 2), (20, 100, 2), (40, 50, 2), (40, 160, 2), (20, 80, 3))


def name_of(size, ratio, lobes) -> str:
    return f"hd{size:g}-i{ratio:g}" + (f"-n{lobes}" if lobes != 2 else "")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--margin", type=float, default=2.0, help="um")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(ROOT / "out" / "design-cases"))
    p.add_argument("--ship", default=str(ROOT / "templates" / "designs"))
    p.add_argument("--only", nargs="*", default=None)
    p.add_argument("--budget-seconds", type=float, default=1e6,
                   help="s; the default leaves the evaluation budget alone to stop the search, "
                        "so that the shipped designs do not depend on the machine's speed")
    a = p.parse_args()
    import gearcad

    out, ship = Path(a.out), Path(a.ship)
    ship.mkdir(parents=True, exist_ok=True)
    rows = []
    for size, ratio, lobes in CASES:
        name = name_of(size, ratio, lobes)
        if a.only and name not in a.only:
            continue
        t0 = time.perf_counter()
        r = gearcad.design(size=size, ratio=ratio, lobes=lobes, jobs=a.jobs, seed=a.seed,
                           margin=a.margin * 1e-3, budget_seconds=a.budget_seconds, base=ROOT / "templates" /
                           "hd20-i80-reference.toml", out=out / name / f"{name}.toml",
                           progress=print)
        wall = time.perf_counter() - t0
        shutil.copyfile(r.path, ship / f"{name}.toml")
        row = {"name": name, "size": size, "ratio": ratio, "lobes": lobes,
               "objective": r.objective, "evaluations": r.evaluations,
               "search_s": r.seconds, "check_s": r.check_seconds, "wall_s": wall,
               "stopped": r.stopped, "verdict": r.verdict, "claimed": r.claimed,
               "min_clearance_um": r.check.min_clearance * 1e3,
               "tolerance_um": r.check.tolerance * 1e3}
        rows.append(row)
        print(f"{name}: objective {r.objective:.4f}, {r.evaluations} evaluations, search "
              f"{r.seconds:.0f} s + check {r.check_seconds:.0f} s; {r.verdict} (min clearance "
              f"{row['min_clearance_um']:+.3f} um over the face width)", flush=True)
    old = json.loads((out / "cases.json").read_text()) if (out / "cases.json").is_file() else []
    rows = [r for r in old if r["name"] not in {x["name"] for x in rows}] + rows
    rows.sort(key=lambda r: [name_of(*c) for c in CASES].index(r["name"]))
    (out / "cases.json").write_text(json.dumps(rows, indent=1))
    print("\n| design | objective | evaluations | search s | check s | min clearance um | verdict |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['name']} | {r['objective']:.4f} | {r['evaluations']} | {r['search_s']:.0f} "
              f"| {r['check_s']:.0f} | {r['min_clearance_um']:+.3f} | {r['verdict']} |")
    return 0 if all(r["verdict"] == "meshes" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
