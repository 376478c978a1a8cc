"""The meshing check as a sequence of small named stages.

``run_checks(design, out_dir, ...)`` resolves the settings, builds the exact 2D clearance engine
(the FS always moves by the exact kinematics; the CS comes from the chosen principle) and runs
the stages in order: 2D sweep, backlash, trajectories, coning sections, 3D interference check
and the report. Each stage takes the :class:`CheckContext` and the results of the stages before
it and returns its own result. The report (``report.html``, ``report.json`` and the PNG plots)
is written into ``out_dir/check/`` atomically: the whole folder appears at once or not at all.
Heavy layers (matplotlib, trimesh) are imported inside the stages that use them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from gearcad.checks.coning import finite_or_none
from gearcad.checks.settings import CheckSettings, resolve_settings
from gearcad.core.design import Design

#: mm: what the default tolerance adds to the flank deviation for the resolution of the sweep
#: (the deviation is measured at the sampled conjugate points, the sweep between them finds
#: the deepest cut up to about 0.02 nm deeper; the 2D engine agrees with a brute force to
#: nanometres)
RESOLUTION = 1e-6

#: the two verdicts, in the API, report.json, the report page and on the console alike
MESHES, INTERFERES = "meshes", "interferes"

TOLERANCE_RULE = ("by default the largest distance of the exact conjugate points from the CS "
                  "flank as built (the fitted arcs and the bridge between them) plus 1 nm for "
                  "the sweep's resolution; [check] allowed_penetration (um) sets another "
                  "(negative: a clearance demanded)")

VERDICT_RULE = ("The set meshes when no FS tooth, placed by the exact kinematics at every WG "
                "angle of the 2D sweep, penetrates the CS deeper than the tolerance: "
                + TOLERANCE_RULE + ". "
                "The 3D check, when run, confirms the 2D sweep or reports where it disagrees. "
                "The coning sections get a verdict of their own, which sets the exit status "
                "only with [check] coning_in_verdict = true (or --coning-verdict). Exit status "
                "0: meshes; 3: interferes.")


@dataclass
class CheckContext:
    """What every stage reads: the design, its analysis, the settings and the 2D engine."""

    design: Design
    analysis: object
    settings: CheckSettings
    engine: object
    kinematics: object
    say: Callable[[str], None]
    contact: object = None        # gearcad.engineering.contact.ContactQuantities, if had
    results: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SweepResult:
    sweep: object                 # gearcad.checks.clearance.Sweep
    tolerance: float              # allowed penetration, mm (negative: clearance demanded)
    tolerance_text: str           # the tolerance in words: its value and where it comes from
    worst_index: tuple[int, int]
    worst_flank: str
    in_contact: np.ndarray        # teeth in contact per WG angle
    max_penetration: float
    verdict: str


@dataclass(frozen=True)
class BacklashResult:
    lobe: dict                    # per tooth over one lobe (gearcad.checks.clearance)
    table: list                   # the first ``backlash_teeth`` teeth from the major axis


# ---------------------------------------------------------------------------------------------
# stages


def penetration_tolerance(analysis, allowed: float | None = None) -> tuple[float, str]:
    """The penetration the verdict allows, mm, and the same in words for the verdict sentence.
    ``allowed`` (mm, from ``[check] allowed_penetration``) where the designer set one; else the
    largest distance of the exact conjugate points from the CS flank as built (the fitted
    arcs and the bridge: a CS built so may cut into the swept tooth that far) plus
    :data:`RESOLUTION`."""
    if allowed is not None:
        um = allowed * 1e3
        if allowed < 0:
            return allowed, (f"the clearance of {-um:g} um demanded ([check] "
                             f"allowed_penetration = {um:g} um)")
        return allowed, f"the tolerance {um:g} um set by [check] allowed_penetration = {um:g} um"
    tol = analysis.flank_deviation + RESOLUTION
    return tol, (f"the tolerance {tol * 1e3:.3f} um (the CS flank as built, from the exact "
                 f"conjugate)")


def where_text(design, tooth: int, theta: float, phi: float, flank: str) -> str:
    """Where a tooth pair is, in words (degrees: this is for people)."""
    return (f"tooth {tooth} at WG angle {math.degrees(theta):.2f} deg "
            f"({math.degrees(phi):+.2f} deg from the major axis), {flank} flank")


def stage_sweep(ctx: CheckContext) -> SweepResult:
    from gearcad.checks.clearance import sweep

    s, d = ctx.settings, ctx.design
    ctx.say(f"  check: 2D sweep, {d.z1} teeth x {s.angles} WG angles x 2 flanks ...")
    sw = sweep(ctx.engine, s.angles)
    both = sw.both
    tol_pen, tol_text = penetration_tolerance(ctx.analysis, s.allowed_penetration)
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    max_pen = float(max(0.0, -both.min()))
    verdict = MESHES if -float(both.min()) <= tol_pen else INTERFERES
    ctx.say(f"  check: min clearance {both.min() * 1e3:.4f} um, max penetration "
            f"{max_pen * 1e3:.4f} um (tolerance {tol_pen * 1e3:.4f} um): {verdict}")
    return SweepResult(sweep=sw, tolerance=tol_pen, tolerance_text=tol_text,
                       worst_index=(int(k[0]), int(k[1])),
                       worst_flank="right" if sw.right[k] <= sw.left[k] else "left",
                       in_contact=(both <= s.contact_tol).sum(axis=0),
                       max_penetration=max_pen, verdict=verdict)


def stage_backlash(ctx: CheckContext) -> BacklashResult:
    d = ctx.design
    ctx.say("  check: backlash ...")
    half = d.z1 // (2 * d.lobes)
    teeth = np.arange(-half, half + 1)
    bl = ctx.engine.backlash(2 * math.pi * teeth / d.z1)
    bl["tooth"] = teeth
    first = [int(np.nonzero(teeth == i)[0][0]) for i in range(ctx.settings.backlash_teeth)]
    table = [{"tooth": int(teeth[j]), "phi": float(bl["phi"][j]),
              "clearance_right": float(bl["clearance_right"][j]),
              "clearance_left": float(bl["clearance_left"][j]),
              "backlash_right": finite_or_none(bl["backlash_right"][j]),
              "backlash_left": finite_or_none(bl["backlash_left"][j])} for j in first]
    return BacklashResult(lobe=bl, table=table)


def stage_trajectories(ctx: CheckContext) -> dict:
    from gearcad.checks.trajectory import trajectories

    return trajectories(ctx.kinematics, ctx.analysis.profile)


def stage_coning(ctx: CheckContext) -> list:
    from gearcad.checks.coning import coning_check, coning_factors

    s = ctx.settings
    if not s.coning:
        return []
    factors = s.coning_factors or coning_factors(ctx.design, s.cup_length)
    ctx.say("  check: coning sections " + ", ".join(f"{f:.4f}" for f in factors) + " x w0 ...")
    main = ctx.results.get("sweep_2d")
    return coning_check(ctx.design, ctx.analysis.profile, ctx.analysis.cs, factors, s.angles,
                        s.backlash_teeth, nominal=(ctx.engine, main.sweep) if main else None)


def stage_interference_3d(ctx: CheckContext) -> dict | None:
    s = ctx.settings
    if not s.run_3d:
        return None
    from gearcad.checks.interference_3d import check_3d

    ctx.say(f"  check: 3D mesh check, {s.angles_3d} WG angles, chord "
            f"{s.tessellation * 1e3:g} um ...")
    m3 = check_3d(ctx.engine, angles=s.angles_3d, tol=s.tessellation, progress=ctx.say)
    ctx.say(f"  check: 3D: {m3['pairs']} placements, {m3['collisions_3d']} collisions vs "
            f"{m3['interferences_2d']} 2D interferences, {len(m3['disagreements'])} "
            f"disagreements ({m3['unexplained']} unexplained)")
    return m3


#: the check stages in the order they run; each result is stored under its name
STAGES: tuple[tuple[str, Callable[[CheckContext], object]], ...] = (
    ("sweep_2d", stage_sweep),
    ("backlash", stage_backlash),
    ("trajectories", stage_trajectories),
    ("coning", stage_coning),
    ("mesh_3d", stage_interference_3d),
)


# ---------------------------------------------------------------------------------------------
# the report


def coning_verdict(ctx: CheckContext) -> dict:
    """The coning sections' own verdict: each section's worst penetration against the same
    tolerance as the design section."""
    r: SweepResult = ctx.results["sweep_2d"]
    secs = ctx.results.get("coning") or []
    if not secs:
        return {"verdict": "not run", "text": "coning sections not run", "in_verdict": False}
    worst = min(secs, key=lambda c: c["min_clearance"])
    bad = -worst["min_clearance"] > r.tolerance
    where = where_text(ctx.design, worst["worst_tooth"], worst["worst_theta"],
                       worst["worst_phi"], worst.get("worst_flank", "right"))
    text = (f"coning sections interfere: {worst['max_penetration'] * 1e3:.3f} um deep in the "
            f"{worst['section']} section (w0 x {worst['factor']:.4f}) at {where}, beyond "
            f"{r.tolerance_text}" if bad else
            f"coning sections mesh: worst penetration {worst['max_penetration'] * 1e3:.3f} um "
            f"({worst['section']} section) within {r.tolerance_text}")
    return {"verdict": INTERFERES if bad else MESHES, "text": text,
            "in_verdict": bool(ctx.settings.coning_in_verdict),
            "max_penetration": worst["max_penetration"], "section": worst["section"]}


def mesh_3d_status(ctx: CheckContext) -> str:
    m3 = ctx.results.get("mesh_3d")
    if m3 is None:
        return "not run"
    n = int(m3.get("unexplained", 0))
    if n == 0:
        return "confirmed: the 3D check agrees with the 2D sweep"
    return f"disagrees: {n} placements where the 3D check and the 2D sweep disagree unexplained"


def summary_section(ctx: CheckContext) -> dict:
    r: SweepResult = ctx.results["sweep_2d"]
    sw, both, k = r.sweep, r.sweep.both, r.worst_index
    worst = {"tooth": int(sw.teeth[k[0]]), "theta": float(sw.theta[k[1]]),
             "phi": float(sw.phi[k]), "flank": r.worst_flank}
    where = where_text(ctx.design, worst["tooth"], worst["theta"], worst["phi"], worst["flank"])
    if r.verdict == MESHES:
        design_text = (f"meshes: smallest clearance {both.min() * 1e3:+.3f} um at {where}, "
                       f"within {r.tolerance_text}")
    elif r.max_penetration > 0 and r.tolerance >= 0:
        design_text = (f"interferes: {r.max_penetration * 1e3:.3f} um deep at {where}, beyond "
                       f"{r.tolerance_text}")
    else:
        design_text = (f"interferes: smallest clearance {both.min() * 1e3:+.3f} um at {where}, "
                       f"short of {r.tolerance_text}")
    cv = coning_verdict(ctx)
    verdict = r.verdict
    text = "The set " + design_text + "."
    if cv["in_verdict"] and cv["verdict"] == INTERFERES:
        verdict = INTERFERES
        text = ("The set " + design_text + "; " + cv["text"] + ".")
    return {
        "verdict": verdict, "verdict_text": text, "rule": VERDICT_RULE,
        "design_verdict": r.verdict, "design_verdict_text": design_text,
        "coning_verdict": cv["verdict"], "coning_verdict_text": cv["text"],
        "coning_in_verdict": cv["in_verdict"],
        "mesh_3d": mesh_3d_status(ctx),
        "basis": "2D sweep" + (", confirmed by the 3D check"
                               if mesh_3d_status(ctx).startswith("confirmed") else
                               "" if ctx.results.get("mesh_3d") is None else
                               "; the 3D check disagrees (see mesh_3d)"),
        "min_clearance": float(both.min()), "max_penetration": r.max_penetration,
        "penetration_tolerance": r.tolerance,
        "penetration_tolerance_why": (r.tolerance_text if ctx.settings.allowed_penetration
                                      is not None else TOLERANCE_RULE.split(";")[0]),
        "worst": worst,
        "interfering_pairs": int((sw.right < 0).sum() + (sw.left < 0).sum()),
        "interfering_pairs_beyond_tolerance": int((sw.right < -r.tolerance).sum()
                                                  + (sw.left < -r.tolerance).sum()),
        "teeth_in_contact": r.in_contact.tolist(),
        "teeth_in_contact_min": int(r.in_contact.min()),
        "teeth_in_contact_max": int(r.in_contact.max()),
    }


DEFINITIONS = {
    "clearance": "signed minimum distance of one side of the FS tooth (half tip line, "
                 "flank, rim between the teeth) to the CS outline; negative: depth of "
                 "interference",
    "backlash": "rotation about the gear centre that closes the gap, times r_p1",
    "wg_angle": "WG turn relative to the CS over one lobe period of the tooth pattern",
    "phi": "undeformed tooth position relative to the WG, reduced to the lobe",
}


def contact_section(analysis, quantities=None) -> tuple[list | None, list[str]]:
    """Hertz pressure and film ratio per conjugate branch, and the warnings of the contact
    quantities. Where no contact point has a finite pressure (no positive relative curvature
    anywhere) there is no table (None) and a warning says so; any other failure is raised,
    not hidden."""
    if quantities is None:
        from gearcad.engineering import contact

        quantities = contact.contact_quantities(analysis)
    summary = quantities.summary()
    warnings = list(quantities.warnings)
    if not summary:
        warnings.append("no contact pressure: no contact point has a positive relative "
                        "curvature, so the Hertz and film figures are left out")
        return None, warnings
    return summary, warnings


def design_warnings(analysis, contact_warnings=()) -> list[str]:
    """Every warning about a design, once each, in one list: the analysis (CS fit, flank
    deviation, neutral length) and the contact quantities (Hertz). ``report.json``,
    ``result.json``, the console and the report page all show this list."""
    out = list(analysis.warnings)
    out += [w for w in contact_warnings if w not in out]
    return out


def cautions(summary: dict, warnings: list[str]) -> list[str]:
    """What a reader should heed beside a verdict that meshes: a coning section that
    interferes outside the verdict, a 3D check that disagrees, and every warning. The report
    page shows them in the verdict box (amber where the set meshes)."""
    out = []
    if summary["coning_verdict"] == INTERFERES and not summary["coning_in_verdict"]:
        out.append(summary["coning_verdict_text"] + " (not in the verdict)")
    if summary["mesh_3d"].startswith("disagrees"):
        out.append("the 3D check " + summary["mesh_3d"])
    return out + list(warnings)


def report_dict(ctx: CheckContext) -> dict:
    """The report as plain data (``report.json``): settings, summary, warnings, tables, the
    map and the contact figures."""
    d, s, res = ctx.design, ctx.settings, ctx.results
    sw = res["sweep_2d"].sweep
    both = sw.both
    bl = res["backlash"]
    traj = res["trajectories"]
    contact, contact_warnings = contact_section(ctx.analysis, ctx.contact)
    warnings = design_warnings(ctx.analysis, contact_warnings)
    summary = summary_section(ctx)
    summary["cautions"] = cautions(summary, warnings)
    report = {
        "name": d.name, "cs_principle": s.cs_principle, "fs_motion": "exact",
        "units": {"length": "mm", "angle": "rad"},
        "settings": {"angles": s.angles, "teeth": int(d.z1), "contact_tol": s.contact_tol,
                     "tessellation": s.tessellation,
                     "angles_3d": s.angles_3d if s.run_3d else None,
                     "allowed_penetration": s.allowed_penetration},
        "definitions": dict(DEFINITIONS),
        "summary": summary,
        "warnings": warnings,
        "backlash": bl.table,
        "backlash_lobe": {k: [finite_or_none(x) for x in np.asarray(v, float)] for k, v in bl.lobe.items()
                          if k not in ("rotation_right", "rotation_left")},
        "per_tooth": [{"tooth": int(i), "min_clearance_right": float(sw.right[j].min()),
                       "min_clearance_left": float(sw.left[j].min()),
                       "max_penetration": float(max(0.0, -both[j].min()))}
                      for j, i in enumerate(sw.teeth)],
        "map": {"theta": sw.theta.tolist(), "teeth": sw.teeth.tolist(),
                "clearance_right": sw.right.tolist(), "clearance_left": sw.left.tolist()},
        "coning": res["coning"],
        "trajectories": {"A_max_radius": float(np.hypot(*traj["A"].T).max()),
                         "A_min_radius": float(np.hypot(*traj["A"].T).min()),
                         "root_max_radius": float(max(np.hypot(*traj["E"].T).max(),
                                                      np.hypot(*traj["M"].T).max()))},
    }
    if contact is not None:
        report["contact"] = contact
    m3 = res.get("mesh_3d")
    if m3 is not None:
        report["mesh_3d"] = {k: v for k, v in m3.items()
                             if k not in ("tooth", "theta", "phi", "clearance_2d",
                                          "clearance_3d", "fcl_contact_depth", "collide_3d")}
        report["mesh_3d"]["fcl_contact_depth_note"] = (
            "fcl's mesh-mesh penetration_depth is local to one triangle pair (fcl #491, #574); "
            "the depth reported is the deepest FS vertex inside the CS mesh")
    return report


def write_report(ctx: CheckContext, report: dict, out_dir,
                 before_commit: Callable[[], None] | None = None) -> Path:
    """Plots, ``report.html`` and ``report.json`` into ``out_dir/check/`` (atomically).
    ``before_commit`` runs once the files are complete, before they are moved into place; if
    it raises, nothing is written (the main job waits there for its solids)."""
    from gearcad.checks import report as rep
    from gearcad.checks.clearance import cs_window
    from gearcad.files import outputs
    from gearcad.core.geometry2d import chain_points

    ctx.say("  check: plots and report ...")
    t = time.perf_counter()
    res, s, a = ctx.results, ctx.settings, ctx.analysis
    r: SweepResult = res["sweep_2d"]
    sw = r.sweep
    target = Path(out_dir) / "check"
    outline = chain_points(cs_window(a.cs), 1e-4)
    with outputs.atomic_dir(target) as tmp:
        tmp = Path(tmp)
        name = f"{ctx.design.name} ({s.cs_principle} CS)"
        d = ctx.design
        figs = {
            "interference_map": rep.plot_map(
                sw.theta, sw.teeth, sw.both, tmp / "interference_map.png",
                f"Clearance by tooth and WG angle: {name}", tolerance=r.tolerance,
                worst=r.worst_index, clear=s.contact_tol),
            "backlash": rep.plot_backlash(res["backlash"].lobe, tmp / "backlash.png",
                                          f"Backlash per tooth, WG still: {name}",
                                          table_teeth=s.backlash_teeth),
            "mesh": rep.plot_mesh(a, ctx.kinematics, sw.both[:, 0], tmp / "mesh.png",
                                  f"Teeth in mesh at the major axis, WG angle 0: {name}"),
            "contact": rep.plot_contact(sw.theta, r.in_contact, tmp / "contact.png",
                                        f"Teeth in contact: {name}", s.contact_tol * 1e3),
            "trajectories": rep.plot_trajectories(
                res["trajectories"], outline, a.roots.xy, a.contact, tmp / "trajectories.png",
                rep.trajectory_title(name, res["trajectories"], d.lobes)),
        }
        contact = report.get("contact")
        report["figures"] = {k: p.name for k, p in figs.items()}
        ctx.timings["report"] = time.perf_counter() - t
        report["timings_s"] = dict(ctx.timings)
        rep.write_html(tmp / "report.html", report, figs, design=ctx.design,
                       contact=contact)
        outputs.write_json(tmp / "report.json", report)
        if before_commit is not None:
            before_commit()
    report["paths"] = {"dir": str(target), "html": str(target / "report.html"),
                       "json": str(target / "report.json"),
                       **{k: str(target / v) for k, v in report["figures"].items()}}
    ctx.say(f"  wrote {target / 'report.html'}, report.json and {len(figs)} plots")
    return target


# ---------------------------------------------------------------------------------------------
# entry points


def prepare(design: Design, settings: CheckSettings, analysis=None,
            progress: Callable[[str], None] | None = print, contact=None) -> CheckContext:
    """The context of a check: the analysis for the CS principle and the exact 2D engine.
    ``contact``: the contact quantities of ``analysis`` where they are already had."""
    from gearcad.checks.clearance import ClearanceEngine
    from gearcad.core.analysis import analyze
    from gearcad.core.kinematics import make_kinematics

    say = progress or (lambda *_: None)
    t0 = time.perf_counter()
    if analysis is None or analysis.principle != settings.cs_principle:
        say(f"  check: conjugate analysis for the CS ({settings.cs_principle}) ...")
        analysis = analyze(design, settings.cs_principle, "envelope", settings.samples)
        contact = None                 # those were of another analysis
    kin = make_kinematics(design, "exact")
    engine = ClearanceEngine(analysis.profile, analysis.cs, kin)
    ctx = CheckContext(design=design, analysis=analysis, settings=settings, engine=engine,
                       kinematics=kin, say=say, contact=contact)
    ctx.timings["setup"] = time.perf_counter() - t0
    return ctx


def run_stages(ctx: CheckContext) -> CheckContext:
    for name, stage in STAGES:
        t = time.perf_counter()
        ctx.results[name] = stage(ctx)
        ctx.timings[name] = time.perf_counter() - t
    return ctx


def check_all(design: Design, out_dir, angles: int | None = None, cs_principle: str = "exact",
              progress=print, analysis=None, run_3d: bool = True, *,
              tessellation: float | None = None, angles_3d: int | None = None,
              contact_tol: float | None = None, backlash_teeth: int | None = None,
              coning=None, cup_length: float | None = None, samples: int = 1001,
              coning_in_verdict: bool | None = None,
              settings: CheckSettings | None = None) -> dict:
    """All meshing checks of ``design`` into ``out_dir/check/``; returns the report dict
    (``report["paths"]`` lists the files written). ``coning``: None (template or the linear
    cup model), False (skip) or three w0 factors (front, middle, rear).
    ``coning_in_verdict``: the coning sections set the verdict too (None: the template's
    ``[check] coning_in_verdict``, else false). ``settings``: already resolved settings
    (:func:`gearcad.checks.settings.resolve_settings`; the keywords before are then unused)."""
    t0 = time.perf_counter()
    if settings is None:
        settings = resolve_settings(design, cs_principle, run_3d, samples, coning,
                                    angles=angles, angles_3d=angles_3d,
                                    tessellation=tessellation, contact_tol=contact_tol,
                                    backlash_teeth=backlash_teeth, cup_length=cup_length,
                                    coning_in_verdict=coning_in_verdict)
    ctx, report = evaluate(design, settings, analysis, progress)
    write_report(ctx, report, out_dir)
    report["timings_s"]["total"] = time.perf_counter() - t0
    return report


def evaluate(design: Design, settings: CheckSettings, analysis=None,
             progress: Callable[[str], None] | None = print,
             contact=None) -> tuple[CheckContext, dict]:
    """Run every stage; returns the context and the report as data (nothing written yet:
    :func:`write_report` writes it). ``contact``: the contact quantities of ``analysis``
    where they are already had."""
    t0 = time.perf_counter()
    ctx = run_stages(prepare(design, settings, analysis, progress, contact))
    report = report_dict(ctx)
    ctx.timings["total"] = time.perf_counter() - t0
    report["timings_s"] = dict(ctx.timings)
    return ctx, report


def verdict_lines(report: dict) -> list[str]:
    """What the console shows at the end of a check: every warning, the coning verdict, the
    3D status and, last, the verdict with its depth and where."""
    s = report["summary"]
    out = [f"  warning: {w}" for w in report.get("warnings", [])]
    out.append(f"  coning: {s['coning_verdict_text']}"
               + (" (enters the verdict)" if s["coning_in_verdict"] else
                  " (not in the verdict)" if s["coning_verdict"] != "not run" else ""))
    out.append(f"  3D check: {s['mesh_3d']}")
    out.append(("VERDICT: interferes. " if s["verdict"] == INTERFERES else
                "VERDICT: meshes. ") + s["verdict_text"])
    return out


def exit_status(report: dict) -> int:
    """0 when the set meshes, 3 when it interferes beyond the tolerance."""
    return 3 if report["summary"]["verdict"] == INTERFERES else 0
