"""``gearcad check TEMPLATE``: meshing checks and their report (issue 4).

Writes ``<out>/<name>/check/``: ``report.html`` (self-contained), ``report.json`` and the PNG
plots. :func:`check_all` is the entry point for ``gearcad run``. Heavy layers (matplotlib,
trimesh) are imported inside the functions that use them.

Template keys (section ``[check]``, see :data:`SECTIONS`; the CLI flags override them).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from .design import Design, Key, at_least, load_design, positive
from .errors import DesignError

DEFAULTS = {"angles": 181, "angles_3d": 37, "tessellation": 2e-5, "contact_tol": 1e-3,
            "backlash_teeth": 10, "coning": True, "cup_length": None}

SECTIONS: dict[str, dict[str, Key]] = {
    "check": {
        "angles": Key(int, required=False, default=None, check=at_least(3),
                      doc="WG angles over one lobe period in the 2D sweep (default 181)"),
        "angles_3d": Key(int, required=False, default=None, check=at_least(1),
                         doc="WG angles of the 3D mesh check (default 37)"),
        "tessellation": Key(float, required=False, default=None, check=positive,
                            doc="chord sagitta of the 3D meshes, mm (default 2e-5)"),
        "contact_tol": Key(float, required=False, default=None, check=positive,
                           doc="a tooth counts as in contact at clearance <= this, mm "
                               "(default 1e-3)"),
        "backlash_teeth": Key(int, required=False, default=None, check=at_least(1),
                              doc="teeth from the major axis in the backlash table (10)"),
        "coning": Key(bool, required=False, default=None,
                      doc="run the linear coning sections (default true)"),
        "coning_front": Key(float, required=False, default=None, check=positive,
                            doc="w0 factor at the front (open end) section"),
        "coning_middle": Key(float, required=False, default=None, check=positive,
                             doc="w0 factor at the middle section"),
        "coning_rear": Key(float, required=False, default=None, check=positive,
                           doc="w0 factor at the rear (diaphragm side) section"),
        "cup_length": Key(float, required=False, default=None, check=positive,
                          doc="diaphragm to the open end of the cup, mm (coning model)"),
    }
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("template", help="TOML design template")
    p.add_argument("--out", default="out", help="output root; writes <out>/<name>/check/")
    p.add_argument("--angles", type=int, default=None,
                   help="WG angles over one lobe period in the 2D sweep (default 181)")
    p.add_argument("--cs-principle", choices=("exact", "approximate"), default="exact",
                   help="principle the CS is designed with (the FS always moves exactly)")
    p.add_argument("--samples", type=int, default=1001, help="profile samples of the analysis")
    p.add_argument("--tessellation", type=float, default=None, metavar="MM",
                   help="chord sagitta of the 3D meshes, mm (default 2e-5 = 0.02 um)")
    p.add_argument("--angles-3d", type=int, default=None,
                   help="WG angles of the 3D check (default 37)")
    p.add_argument("--no-3d", action="store_true", help="skip the 3D trimesh check")
    p.add_argument("--contact-tol", type=float, default=None, metavar="MM",
                   help="clearance counted as contact, mm (default 0.001)")
    p.add_argument("--backlash-teeth", type=int, default=None,
                   help="teeth from the major axis in the backlash table (default 10)")
    p.add_argument("--coning", type=float, nargs=3, default=None,
                   metavar=("FRONT", "MIDDLE", "REAR"),
                   help="w0 factors of the coning sections (default: linear cup model)")
    p.add_argument("--cup-length", type=float, default=None, metavar="MM",
                   help="cup length for the linear coning model (default 0.6 d)")
    p.add_argument("--no-coning", action="store_true", help="skip the coning sections")


def _options(design: Design, **given) -> dict:
    """CLI value, else the template's [check] value, else the default; validated."""
    tpl = (design.parts or {}).get("check", {}) or {}
    opt = {}
    for k, v in DEFAULTS.items():
        g = given.get(k)
        opt[k] = g if g is not None else (tpl.get(k) if tpl.get(k) is not None else v)
    f = given.get("coning_factors")
    if f is None and any(tpl.get(f"coning_{s}") is not None for s in ("front", "middle", "rear")):
        f = tuple(tpl.get(f"coning_{s}") or 1.0 for s in ("front", "middle", "rear"))
    opt["coning_factors"] = f
    if opt["angles"] < 3:
        raise DesignError(f"check.angles = {opt['angles']}: must be >= 3")
    if opt["angles_3d"] < 1:
        raise DesignError(f"check.angles_3d = {opt['angles_3d']}: must be >= 1")
    if not opt["tessellation"] > 0 or opt["tessellation"] > 0.01:
        raise DesignError(f"check.tessellation = {opt['tessellation']}: must lie in (0, 0.01] mm")
    if not opt["contact_tol"] > 0:
        raise DesignError(f"check.contact_tol = {opt['contact_tol']}: must be > 0")
    if not 1 <= opt["backlash_teeth"] <= design.z1 // 2:
        raise DesignError(f"check.backlash_teeth = {opt['backlash_teeth']}: must lie in "
                          f"[1, {design.z1 // 2}]")
    if f is not None and (len(f) != 3 or min(f) <= 0 or max(f) > 2):
        raise DesignError(f"check.coning = {f}: three w0 factors in (0, 2]")
    if opt["cup_length"] is not None and opt["cup_length"] <= 0:
        raise DesignError(f"check.cup_length = {opt['cup_length']}: must be > 0")
    return opt


def run(args) -> int:
    design = load_design(args.template)
    if args.samples < 11:
        raise DesignError(f"--samples = {args.samples}: must be at least 11")
    out_dir = Path(args.out) / design.name
    check_all(design, out_dir, angles=args.angles, cs_principle=args.cs_principle,
              run_3d=not args.no_3d, tessellation=args.tessellation, angles_3d=args.angles_3d,
              contact_tol=args.contact_tol, backlash_teeth=args.backlash_teeth,
              coning=False if args.no_coning else (tuple(args.coning) if args.coning else None),
              cup_length=args.cup_length, samples=args.samples)
    return 0


def check_all(design: Design, out_dir, angles: int | None = 181, cs_principle: str = "exact",
              progress=print, analysis=None, run_3d: bool = True, *,
              tessellation: float | None = None, angles_3d: int | None = None,
              contact_tol: float | None = None, backlash_teeth: int | None = None,
              coning=None, cup_length: float | None = None, samples: int = 1001) -> dict:
    """All meshing checks of ``design`` into ``out_dir/check/``; returns the report dict
    (``report["paths"]`` lists the files written). ``coning``: None (linear cup model),
    False (skip) or three w0 factors (front, middle, rear)."""
    from . import atomic
    from .analysis import analyze
    from .clearance import ClearanceEngine, cs_window, sweep
    from .coning import coning_check, coning_factors
    from .geometry2d import chain_points
    from .kinematics import make_kinematics
    from .trajectory import trajectories
    from . import report as rep

    say = progress or (lambda *_: None)
    opt = _options(design, angles=angles, angles_3d=angles_3d, tessellation=tessellation,
                   contact_tol=contact_tol, backlash_teeth=backlash_teeth,
                   cup_length=cup_length,
                   coning_factors=coning if isinstance(coning, tuple) else None)
    if coning is False:
        opt["coning"] = False
    if cs_principle not in ("exact", "approximate"):
        raise DesignError(f"cs_principle = {cs_principle!r}: must be 'exact' or 'approximate'")
    timings = {}
    t0 = time.perf_counter()
    if analysis is None or analysis.principle != cs_principle:
        say(f"  check: conjugate analysis for the CS ({cs_principle}) ...")
        analysis = analyze(design, cs_principle, "envelope", samples)
    cs, profile = analysis.cs, analysis.profile
    kin = make_kinematics(design, "exact")
    engine = ClearanceEngine(profile, cs, kin)
    timings["setup"] = time.perf_counter() - t0

    t = time.perf_counter()
    say(f"  check: 2D sweep, {design.z1} teeth x {opt['angles']} WG angles x 2 flanks ...")
    sw = sweep(engine, opt["angles"])
    timings["sweep_2d"] = time.perf_counter() - t
    both = sw.both
    fits = [f for f in (cs.concave, cs.convex) if f is not None]
    tol_pen = max(f.max_deviation for f in fits)
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    worst_flank = "right" if sw.right[k] <= sw.left[k] else "left"
    in_contact = (both <= opt["contact_tol"]).sum(axis=0)
    max_pen = float(max(0.0, -both.min()))
    verdict = "pass" if max_pen <= tol_pen else "interference"
    say(f"  check: min clearance {both.min() * 1e3:.4f} um, max penetration "
        f"{max_pen * 1e3:.4f} um (tolerance {tol_pen * 1e3:.4f} um): {verdict}")

    t = time.perf_counter()
    say("  check: backlash ...")
    half = design.z1 // (2 * design.lobes)
    teeth_bl = np.arange(-half, half + 1)
    bl = engine.backlash(2 * math.pi * teeth_bl / design.z1)
    bl["tooth"] = teeth_bl
    timings["backlash"] = time.perf_counter() - t
    first = [int(np.nonzero(teeth_bl == i)[0][0]) for i in range(opt["backlash_teeth"])]
    table = [{"tooth": int(teeth_bl[j]), "phi": float(bl["phi"][j]),
              "clearance_right": float(bl["clearance_right"][j]),
              "clearance_left": float(bl["clearance_left"][j]),
              "backlash_right": _num(bl["backlash_right"][j]),
              "backlash_left": _num(bl["backlash_left"][j])} for j in first]

    t = time.perf_counter()
    traj = trajectories(kin, profile)
    timings["trajectories"] = time.perf_counter() - t

    coning_rows = []
    if opt["coning"]:
        t = time.perf_counter()
        factors = opt["coning_factors"] or coning_factors(design, opt["cup_length"])
        say("  check: coning sections " + ", ".join(f"{f:.4f}" for f in factors) + " x w0 ...")
        coning_rows = coning_check(design, profile, cs, factors, opt["angles"],
                                   opt["backlash_teeth"])
        timings["coning"] = time.perf_counter() - t

    m3 = None
    if run_3d:
        from .mesh_check import check_3d

        t = time.perf_counter()
        say(f"  check: 3D mesh check, {opt['angles_3d']} WG angles, chord "
            f"{opt['tessellation'] * 1e3:g} um ...")
        m3 = check_3d(engine, angles=opt["angles_3d"], tol=opt["tessellation"], progress=say)
        timings["mesh_3d"] = time.perf_counter() - t
        say(f"  check: 3D: {m3['pairs']} placements, {m3['collisions_3d']} collisions vs "
            f"{m3['interferences_2d']} 2D interferences, {len(m3['disagreements'])} "
            f"disagreements ({m3['unexplained']} unexplained)")

    report = {
        "name": design.name, "cs_principle": cs_principle, "fs_motion": "exact",
        "units": {"length": "mm", "angle": "rad"},
        "settings": {"angles": opt["angles"], "teeth": int(design.z1),
                     "contact_tol": opt["contact_tol"], "tessellation": opt["tessellation"],
                     "angles_3d": opt["angles_3d"] if run_3d else None},
        "definitions": {
            "clearance": "signed minimum distance of one side of the FS tooth (half tip line, "
                         "flank, root line) to the CS outline; negative: depth of interference",
            "backlash": "rotation about the gear centre that closes the gap, times r_p1",
            "wg_angle": "WG turn relative to the CS over one lobe period of the tooth pattern",
            "phi": "undeformed tooth position relative to the WG, reduced to the lobe"},
        "summary": {
            "min_clearance": float(both.min()), "max_penetration": max_pen,
            "penetration_tolerance": tol_pen,
            "penetration_tolerance_why": "largest deviation of the fitted CS arcs from the "
                                         "exact conjugate points",
            "verdict": verdict,
            "verdict_text": ("no penetration beyond the fitted arcs' deviation"
                             if verdict == "pass" else
                             f"interference: {max_pen * 1e3:.3f} um deep"),
            "worst": {"tooth": int(sw.teeth[k[0]]), "theta": float(sw.theta[k[1]]),
                      "phi": float(sw.phi[k]), "flank": worst_flank},
            "interfering_pairs": int((sw.right < 0).sum() + (sw.left < 0).sum()),
            "interfering_pairs_beyond_tolerance": int((sw.right < -tol_pen).sum()
                                                      + (sw.left < -tol_pen).sum()),
            "teeth_in_contact": in_contact.tolist(),
            "teeth_in_contact_min": int(in_contact.min()),
            "teeth_in_contact_max": int(in_contact.max()),
        },
        "backlash": table,
        "backlash_lobe": {k2: [_num(x) for x in np.asarray(v, float)] for k2, v in bl.items()
                          if k2 not in ("rotation_right", "rotation_left")},
        "per_tooth": [{"tooth": int(i), "min_clearance_right": float(sw.right[j].min()),
                       "min_clearance_left": float(sw.left[j].min()),
                       "max_penetration": float(max(0.0, -both[j].min()))}
                      for j, i in enumerate(sw.teeth)],
        "map": {"theta": sw.theta.tolist(), "teeth": sw.teeth.tolist(),
                "clearance_right": sw.right.tolist(), "clearance_left": sw.left.tolist()},
        "coning": coning_rows,
        "trajectories": {"A_max_radius": float(np.hypot(*traj["A"].T).max()),
                         "A_min_radius": float(np.hypot(*traj["A"].T).min())},
    }
    if m3 is not None:
        report["mesh_3d"] = {k2: v for k2, v in m3.items()
                             if k2 not in ("tooth", "theta", "phi", "clearance_2d",
                                           "clearance_3d", "fcl_contact_depth", "collide_3d")}
        report["mesh_3d"]["fcl_contact_depth_note"] = (
            "fcl's mesh-mesh penetration_depth is local to one triangle pair (fcl #491, #574); "
            "the depth reported is the deepest FS vertex inside the CS mesh")

    say("  check: plots and report ...")
    t = time.perf_counter()
    target = Path(out_dir) / "check"
    outline = chain_points(cs_window(cs), 1e-4)
    with atomic.atomic_dir(target) as tmp:
        tmp = Path(tmp)
        name = f"{design.name} ({cs_principle} CS)"
        figs = {
            "backlash": rep.plot_backlash(bl, tmp / "backlash.png", f"Backlash per tooth: {name}"),
            "interference_map": rep.plot_map(sw.theta, sw.teeth, both,
                                             tmp / "interference_map.png",
                                             f"Clearance map: {name}", threshold=tol_pen),
            "trajectories": rep.plot_trajectories(traj, outline, analysis.roots.xy,
                                                  analysis.contact, tmp / "trajectories.png",
                                                  f"Trajectories, quarter WG turn: {name}"),
            "contact": rep.plot_contact(sw.theta, in_contact, tmp / "contact.png",
                                        f"Teeth in contact: {name}", opt["contact_tol"] * 1e3),
        }
        report["figures"] = {k2: p.name for k2, p in figs.items()}
        timings["report"] = time.perf_counter() - t
        timings["total"] = time.perf_counter() - t0
        report["timings_s"] = timings
        rep.write_html(tmp / "report.html", report, figs)
        atomic.write_json(tmp / "report.json", report)
    report["paths"] = {"dir": str(target), "html": str(target / "report.html"),
                       "json": str(target / "report.json"),
                       **{k2: str(target / v) for k2, v in report["figures"].items()}}
    say(f"  wrote {target / 'report.html'}, report.json and {len(figs)} plots")
    return report


def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def main(argv=None) -> int:  # pragma: no cover - convenience for python -m
    p = argparse.ArgumentParser(prog="gearcad check")
    add_arguments(p)
    return run(p.parse_args(argv))
