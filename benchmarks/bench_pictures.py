"""Benchmark: the CPU time of the main job's pictures, per figure function, medians.

The inputs are those of the reference design's main job: the job runs once in this process
(``gearcad.run``, solids included) with each figure function wrapped so that its arguments
are kept, and they are pickled to ``--inputs`` (reused by later runs). Each figure function
then draws ``--repeats`` times into a temporary folder; the process CPU time (``time
.process_time``, the Agg drawing runs in this process) and the wall time are reported as
medians. With ``--baseline REV`` the modules as they were at git revision ``REV`` are loaded
from ``git show`` into this process and timed in the same way, interleaved with the current
ones, and the ratio is printed.

    python benchmarks/bench_pictures.py [--inputs /tmp/pictures_inputs.pkl] [--repeats 5]
                                        [--baseline REV] [--only write_animation,plot_map]
                                        [--keep DIR]
"""

from __future__ import annotations

import argparse
import importlib
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "templates" / "hd20-i80-reference.toml"

#: figure function -> (module, file name it writes)
FIGURES = {
    "plot_analysis": ("gearcad.pictures.conjugate", "conjugate.png"),
    "plot_map": ("gearcad.checks.report", "interference_map.png"),
    "plot_backlash": ("gearcad.checks.report", "backlash.png"),
    "plot_mesh": ("gearcad.checks.report", "mesh.png"),
    "plot_contact": ("gearcad.checks.report", "contact.png"),
    "plot_trajectories": ("gearcad.checks.report", "trajectories.png"),
    "plot_loaded": ("gearcad.engineering.load", "loaded.png"),
    "plot_sections": ("gearcad.pictures.mesh_animation", "sections.png"),
    "write_animation": ("gearcad.pictures.mesh_animation", "mesh_animation.gif"),
}


def capture(path: Path, template: Path = TEMPLATE) -> dict:
    """Run the main job once with every figure function wrapped; pickle their arguments."""
    import gearcad

    kept: dict = {}
    originals = {}
    for name, (mod_name, _) in FIGURES.items():
        mod = importlib.import_module(mod_name)
        f = getattr(mod, name)
        originals[name] = (mod, f)

        def wrapped(*a, _f=f, _name=name, **k):
            kept[_name] = (a, k)
            return _f(*a, **k)

        setattr(mod, name, wrapped)
    try:
        d = gearcad.load_design(str(template))
        with tempfile.TemporaryDirectory() as tmp:
            gearcad.run(d, Path(tmp) / d.name, progress=None)
    finally:
        for name, (mod, f) in originals.items():
            setattr(mod, name, f)
    with open(path, "wb") as fh:
        pickle.dump(kept, fh)
    return kept


def load_inputs(path: Path) -> dict:
    if not path.exists():
        print(f"capturing the figure inputs from the main job into {path} ...", flush=True)
        return capture(path)
    with open(path, "rb") as fh:
        return pickle.load(fh)


def old_module(mod_name: str, rev: str) -> types.ModuleType:
    """The module ``mod_name`` as it was at git revision ``rev`` (a fresh module object)."""
    rel = mod_name.replace(".", "/") + ".py"
    src = subprocess.run(["git", "show", f"{rev}:{rel}"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    mod = types.ModuleType(mod_name + "_at_" + rev)
    mod.__file__ = str(ROOT / rel)
    sys.modules[mod.__name__] = mod           # dataclasses look their module up there
    exec(compile(src, mod.__file__, "exec"), mod.__dict__)
    return mod


def call(f, args, kwargs, out: Path):
    """Call a figure function with its path argument replaced by ``out``."""
    args = tuple(out if isinstance(a, Path) else a for a in args)
    kwargs = {k: (out if isinstance(v, Path) else v) for k, v in kwargs.items()}
    return f(*args, **kwargs)


def timed(f, args, kwargs, out: Path) -> tuple[float, float]:
    c, w = time.process_time(), time.perf_counter()
    call(f, args, kwargs, out)
    return time.process_time() - c, time.perf_counter() - w


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inputs", type=Path, default=Path(tempfile.gettempdir())
                    / "gearcad_pictures_inputs.pkl")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline", default=None, help="git revision of the old figure code")
    ap.add_argument("--only", default=None, help="comma-separated figure functions")
    ap.add_argument("--keep", type=Path, default=None, help="keep the pictures drawn here")
    args = ap.parse_args(argv)
    inputs = load_inputs(args.inputs)
    names = [n for n in FIGURES if n in inputs]
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    import matplotlib

    matplotlib.use("Agg", force=True)
    new = {n: getattr(importlib.import_module(FIGURES[n][0]), n) for n in names}
    old = {}
    if args.baseline:
        mods = {}
        for n in names:
            m = FIGURES[n][0]
            mods.setdefault(m, old_module(m, args.baseline))
            old[n] = getattr(mods[m], n)
    out_root = Path(tempfile.mkdtemp(prefix="bench_pictures_"))
    results: dict = {}
    for n in names:
        a, k = inputs[n]
        fname = FIGURES[n][1]
        runs: dict = {"new": [], "old": []}
        for r in range(args.repeats):
            for which, f in (("old", old.get(n)), ("new", new[n])):
                if f is None:
                    continue
                d = out_root / which
                d.mkdir(exist_ok=True)
                runs[which].append(timed(f, a, k, d / fname))
        row = {w: (statistics.median(c for c, _ in v), statistics.median(t for _, t in v))
               for w, v in runs.items() if v}
        results[n] = row
        line = f"{n:18s} new cpu {row['new'][0]:6.3f} s  wall {row['new'][1]:6.3f} s"
        if "old" in row:
            line += (f"   old cpu {row['old'][0]:6.3f} s  wall {row['old'][1]:6.3f} s"
                     f"   speed-up {row['old'][0] / max(row['new'][0], 1e-9):5.1f}x")
        print(line, flush=True)
    tot = {w: sum(results[n][w][0] for n in names if w in results[n]) for w in ("new", "old")}
    line = f"{'all figures':18s} new cpu {tot['new']:6.3f} s"
    if args.baseline:
        line += f"   old cpu {tot['old']:6.3f} s   speed-up {tot['old'] / max(tot['new'], 1e-9):5.1f}x"
    print(line)
    if args.keep:
        import shutil

        shutil.copytree(out_root, args.keep, dirs_exist_ok=True)
    import shutil

    shutil.rmtree(out_root, ignore_errors=True)
    return results


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
