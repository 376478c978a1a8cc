"""The meshing check as a sequence of small named stages.

``run_checks(design, out_dir, ...)`` resolves the settings, builds the exact 2D clearance engine
(the FS always moves by the exact kinematics; the CS comes from the chosen principle) and runs
the stages in order: 2D sweep, backlash, trajectories, coning sections, the mesh check of the
built parts (:mod:`gearcad.checks.parts_job`, started beside the 2D stages) and the report.
The verdict covers the whole face width: every section of the 2D coning stage and of the mesh
check enters it (``[check] coning = false``: the nominal section only, and the sentence says
so), and where the 2D engine and the mesh check differ beyond the band the deeper one counts. Each stage takes the :class:`CheckContext` and the results of the stages before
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

VERDICT_RULE = ("The set meshes when no FS tooth penetrates the CS deeper than the tolerance "
                "in any section of the face width, at any WG angle: " + TOLERANCE_RULE + ". "
                "Each section (front, middle and rear by default, under the coning model of "
                "the FS; [check] coning = false: the nominal section only) is judged by the "
                "exact 2D engine and by the mesh check of the built parts (the B-rep of the "
                "STEP files, or the STEP files given); where the two differ by more than the "
                "mesh check's band, the deeper one counts. Exit status 0: meshes; "
                "3: interferes.")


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
    parts_job: object = None      # the mesh check of the built parts, running beside (parts_job)
    results: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SweepResult:
    sweep: object                 # gearcad.checks.clearance.Sweep
    tolerance: float              # allowed penetration, mm (negative: clearance demanded)
    tolerance_text: str           # the tolerance in words: its value and where it comes from
    tolerance_why: str            # the rule that gave it (report.json's "why")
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


def penetration_tolerance(analysis, allowed: float | None = None) -> tuple[float, str, bool]:
    """The penetration the verdict allows, mm, the same in words for the verdict sentence,
    and whether it is the default rule's. ``allowed`` (mm, from ``[check]
    allowed_penetration``) where the designer set one; else the largest distance of the exact
    conjugate points from the CS flank as built (the fitted arcs and the bridge: a CS built so
    may cut into the swept tooth that far) plus :data:`RESOLUTION`."""
    if allowed is not None:
        um = allowed * 1e3
        if allowed < 0:
            return allowed, (f"the clearance of {-um:g} um demanded ([check] "
                             f"allowed_penetration = {um:g} um)"), False
        return (allowed, f"the tolerance {um:g} um set by [check] allowed_penetration = "
                         f"{um:g} um", False)
    tol = analysis.flank_deviation + RESOLUTION
    if analysis.design.parts.get("circular_spline", {}).get("exact_spline"):
        # the 2D engine sweeps the fitted arcs; the tolerance stays theirs, so that its
        # sections and the mesh check of the spline flank are judged alike
        return tol, (f"the tolerance {tol * 1e3:.3f} um (the fitted CS arcs the 2D engine "
                     f"sweeps, from the exact conjugate; the CS is built with spline flanks "
                     f"{analysis.cs.spline_deviation * 1e3:.4f} um from it)"), False
    return tol, (f"the tolerance {tol * 1e3:.3f} um (the CS flank as built, from the exact "
                 f"conjugate)"), True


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
    tol_pen, tol_text, by_rule = penetration_tolerance(ctx.analysis, s.allowed_penetration)
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    max_pen = float(max(0.0, -both.min()))
    verdict = MESHES if -float(both.min()) <= tol_pen else INTERFERES
    ctx.say(f"  check: min clearance {both.min() * 1e3:.4f} um, max penetration "
            f"{max_pen * 1e3:.4f} um (tolerance {tol_pen * 1e3:.4f} um): {verdict}")
    return SweepResult(sweep=sw, tolerance=tol_pen, tolerance_text=tol_text,
                       tolerance_why=TOLERANCE_RULE.split(";")[0] if by_rule else tol_text,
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
    mod = ctx.analysis.modification
    engines = None
    if mod is not None and mod.any:
        from gearcad.checks.axial import section_engine
        from gearcad.core.modification import section_profile

        # each end section's own modified tooth; the middle one is the nominal engine's
        # (ctx.engine, its sweep already made)
        b = mod.face_width
        engines = [section_engine(ctx.design, ctx.analysis.cs,
                                  section_profile(ctx.design, mod, float(mod.zeta(z))), f)
                   if z != mod.nominal_z or f != 1.0 else None
                   for z, f in zip((0.0, mod.nominal_z, b), factors)]
    return coning_check(ctx.design, ctx.analysis.profile, ctx.analysis.cs, factors, s.angles,
                        s.backlash_teeth, nominal=(ctx.engine, main.sweep) if main else None,
                        engines=engines)


def stage_loaded(ctx: CheckContext):
    """The loaded behaviour at the template's torques and speeds (rated torque included):
    :func:`gearcad.checks.mesh_gaps.loaded_behaviour`; None where the settings skip it."""
    if not ctx.settings.loaded:
        return None
    from gearcad.checks.mesh_gaps import loaded_behaviour

    ctx.say("  check: loaded behaviour at the rated torque ...")
    return loaded_behaviour(ctx.analysis)


def stage_parts(ctx: CheckContext) -> dict | None:
    """The mesh check of the built parts (:mod:`gearcad.checks.parts_job`): the job started
    beside the 2D stages, or one run now. ``{"check": PartsCheck, "frames": ..., ...}``."""
    s = ctx.settings
    if not s.run_3d:
        return None
    from gearcad.checks import parts_job

    job = ctx.parts_job
    if job is None:
        job = parts_job.start(s, parallel=False)
        job.send_analysis(ctx.analysis)
    ctx.say(f"  check: mesh check of the built parts, "
            f"{s.sections if s.coning else 1} section(s) x {s.angles_3d} WG angles, "
            f"deflection {s.tessellation * 1e3:g} um ...")
    out = job.result(ctx.say)
    pc = out["check"]
    ctx.say(f"  check: mesh check: {pc.sentence()} ({out['seconds']['total']:.1f} s)")
    return out


#: the check stages in the order they run; each result is stored under its name
STAGES: tuple[tuple[str, Callable[[CheckContext], object]], ...] = (
    ("sweep_2d", stage_sweep),
    ("backlash", stage_backlash),
    ("trajectories", stage_trajectories),
    ("coning", stage_coning),
    ("loaded", stage_loaded),
    ("parts", stage_parts),
)


# ---------------------------------------------------------------------------------------------
# the report


def coning_verdict(ctx: CheckContext) -> dict:
    """The 2D coning sections on their own: each section's worst penetration against the same
    tolerance as the design section (they enter the set's verdict through
    :func:`face_width`)."""
    r: SweepResult = ctx.results["sweep_2d"]
    secs = ctx.results.get("coning") or []
    if not secs:
        return {"verdict": "not run", "text": "coning sections not run"}
    worst = min(secs, key=lambda c: c["min_clearance"])
    bad = -worst["min_clearance"] > r.tolerance
    where = where_text(ctx.design, worst["worst_tooth"], worst["worst_theta"],
                       worst["worst_phi"], worst.get("worst_flank", "right"))
    text = (f"coning sections interfere: {worst['max_penetration'] * 1e3:.3f} um deep in the "
            f"{worst['section']} section (w0 x {worst['factor']:.4f}) at {where}, beyond "
            f"{r.tolerance_text}" if bad else
            f"coning sections mesh: worst penetration {worst['max_penetration'] * 1e3:.3f} um "
            f"({worst['section']} section) within {r.tolerance_text}"
            if worst["min_clearance"] < 0 else
            f"coning sections mesh: smallest clearance {worst['min_clearance'] * 1e3:+.3f} um "
            f"({worst['section']} section), no penetration")
    return {"verdict": INTERFERES if bad else MESHES, "text": text,
            "max_penetration": worst["max_penetration"], "section": worst["section"]}


def _mesh_rows(pc) -> list[dict]:
    """Per section of the mesh check: its smallest clearance and where."""
    out = []
    for k, name in enumerate(pc.sections):
        b = np.minimum(pc.right[k], pc.left[k])
        i, j = np.unravel_index(int(np.argmin(b)), b.shape)
        out.append({"section": name, "z": float(pc.z[k]), "factor": float(pc.factors[k]),
                    "clearance": float(b[i, j]),
                    "where": {"tooth": int(pc.teeth[i]), "theta": float(pc.theta[j]),
                              "phi": float(pc.phi[i, j]),
                              "flank": "right" if pc.right[k, i, j] <= pc.left[k, i, j]
                              else "left"}})
    return out


def face_width(ctx: CheckContext) -> list[dict]:
    """The sections of the face width that enter the verdict, front to rear: per section the
    2D engine's smallest clearance (the nominal sweep, or the coning stage's section) and the
    mesh check's, and the one that counts: the 2D engine's where the two agree within the
    mesh check's band, else the deeper one (``disagrees``)."""
    r: SweepResult = ctx.results["sweep_2d"]
    sw, k = r.sweep, r.worst_index
    rows: dict[str, dict] = {}
    secs = ctx.results.get("coning") or []
    if secs:
        for c in secs:
            rows[c["section"]] = {"section": c["section"], "factor": c["factor"], "z": None,
                                  "clearance_2d": c["min_clearance"],
                                  "where_2d": {"tooth": c["worst_tooth"],
                                               "theta": c["worst_theta"],
                                               "phi": c["worst_phi"],
                                               "flank": c.get("worst_flank", "right")}}
    else:
        rows["middle"] = {"section": "middle", "factor": 1.0, "z": None,
                          "clearance_2d": float(sw.both.min()),
                          "where_2d": {"tooth": int(sw.teeth[k[0]]),
                                       "theta": float(sw.theta[k[1]]),
                                       "phi": float(sw.phi[k]), "flank": r.worst_flank}}
    parts = ctx.results.get("parts")
    band = None
    order = list(rows)
    if parts is not None:
        pc = parts["check"]
        band = float(pc.band)
        order = []
        for m in _mesh_rows(pc):
            row = rows.setdefault(m["section"], {"section": m["section"], "clearance_2d": None,
                                                 "where_2d": None})
            row.update(z=m["z"], factor=m["factor"], clearance_mesh=m["clearance"],
                       where_mesh=m["where"])
            order.append(m["section"])
        order += [n for n in rows if n not in order]
    out = []
    for name in order:
        row = rows[name]
        c2, cm = row.get("clearance_2d"), row.get("clearance_mesh")
        row.setdefault("clearance_mesh", None)
        row.setdefault("where_mesh", None)
        row["band"] = band
        row["disagrees"] = bool(c2 is not None and cm is not None
                                and abs(c2 - cm) > band + RESOLUTION)
        if cm is None or (c2 is not None and (not row["disagrees"] or c2 <= cm)):
            row.update(clearance=c2, where=row["where_2d"], source="2D engine")
        else:
            row.update(clearance=cm, where=row["where_mesh"], source="mesh check")
        out.append(row)
    return out


def parts_status(ctx: CheckContext, rows: list[dict]) -> str:
    """The mesh check of the built parts in words: not run, agrees, or where it differs."""
    parts = ctx.results.get("parts")
    if parts is None:
        return "not run"
    pc = parts["check"]
    src = pc.sources
    given = [f"{k.replace('_', ' ')} from {v}" for k, v in src.items() if v != "built"]
    head = f"{pc.sentence()}" + (f"; {', '.join(given)}" if given else "")
    bad = [r for r in rows if r["disagrees"]]
    if not bad:
        return f"agrees with the 2D engine within its band: {head}"
    return ("differs from the 2D engine beyond its band in the "
            + ", ".join(f"{r['section']} section (2D {r['clearance_2d'] * 1e3:+.3f} um, mesh "
                        f"{r['clearance_mesh'] * 1e3:+.3f} um)" for r in bad)
            + f", band {pc.band * 1e3:.3f} um, the deeper counts: {head}")


def summary_section(ctx: CheckContext) -> dict:
    r: SweepResult = ctx.results["sweep_2d"]
    sw, both, k = r.sweep, r.sweep.both, r.worst_index
    nominal = {"tooth": int(sw.teeth[k[0]]), "theta": float(sw.theta[k[1]]),
               "phi": float(sw.phi[k]), "flank": r.worst_flank}
    where = where_text(ctx.design, nominal["tooth"], nominal["theta"], nominal["phi"],
                       nominal["flank"])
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
    rows = face_width(ctx)
    status = parts_status(ctx, rows)
    worst_row = min(rows, key=lambda x: x["clearance"])
    w = worst_row["where"]
    c_min = float(worst_row["clearance"])
    pen = max(0.0, -c_min)
    verdict = MESHES if -c_min <= r.tolerance else INTERFERES
    coning = bool(ctx.settings.coning)
    section = worst_row["section"]
    at = (f"the {section} section" + (f" (z = {worst_row['z']:.3g} mm from the front, w0 x "
                                      f"{worst_row['factor']:.4f})"
                                      if coning and worst_row.get("z") is not None else
                                      f" (w0 x {worst_row['factor']:.4f})" if coning else "")
          + " at " + where_text(ctx.design, w["tooth"], w["theta"], w["phi"], w["flank"]))
    by = ("by the mesh check of the built parts" + (
        f" (the 2D engine finds {worst_row['clearance_2d'] * 1e3:+.3f} um there: they differ "
        f"beyond the band)" if worst_row.get("clearance_2d") is not None else "")
          if worst_row["source"] == "mesh check" else
          "by the 2D engine" + (" (the mesh check of the built parts agrees within its band)"
                                if worst_row.get("clearance_mesh") is not None else ""))
    scope = ("checked over the whole face width (" + ", ".join(x["section"] for x in rows)
             + " sections)" if coning else
             "checked in the nominal section only ([check] coning = false: the coning along "
             "the face width is not checked)")
    if verdict == MESHES:
        text = (f"The set, {scope}, meshes: smallest clearance {c_min * 1e3:+.3f} um in {at}, "
                f"{by}, within {r.tolerance_text}.")
    elif pen > 0 and r.tolerance >= 0:
        text = (f"The set, {scope}, interferes: {pen * 1e3:.3f} um deep in {at}, {by}, beyond "
                f"{r.tolerance_text}.")
    else:
        text = (f"The set, {scope}, interferes: smallest clearance {c_min * 1e3:+.3f} um in "
                f"{at}, {by}, short of {r.tolerance_text}.")
    if ctx.results.get("parts") is None and ctx.settings.run_3d is False:
        text = text[:-1] + " (the built parts were not checked: 2D engine only)."
    parts = ctx.results.get("parts")
    return {
        "verdict": verdict, "verdict_text": text, "rule": VERDICT_RULE,
        "design_verdict": r.verdict, "design_verdict_text": design_text,
        "coning_verdict": cv["verdict"], "coning_verdict_text": cv["text"],
        "face_width_in_verdict": coning,
        "face_width": rows,
        "parts_check": status,
        "band": None if parts is None else float(parts["check"].band),
        "basis": ("the 2D engine and the mesh check of the built parts" if parts is not None
                  else "the 2D engine"),
        "min_clearance": c_min, "max_penetration": pen,
        "design_min_clearance": float(both.min()),
        "penetration_tolerance": r.tolerance,
        "penetration_tolerance_why": r.tolerance_why,
        "worst": {**w, "section": section, "source": worst_row["source"]},
        "design_worst": nominal,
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
    """What a reader should heed beside the verdict: the nominal section judged alone
    (``[check] coning = false``), a mesh check that differs from the 2D engine beyond its
    band, and every warning. The report page shows them in the verdict box (amber where the
    set meshes)."""
    out = []
    if not summary.get("face_width_in_verdict", True):
        out.append("the nominal section only: the coning of the face width is not checked "
                   "([check] coning = false)")
    if str(summary.get("parts_check", "")).startswith("differs"):
        out.append("the mesh check of the built parts " + summary["parts_check"])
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
                     "tessellation": s.tessellation if s.run_3d else None,
                     "angles_3d": s.angles_3d if s.run_3d else None,
                     "sections": (s.sections if s.coning else 1) if s.run_3d else None,
                     "coning": s.coning,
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
    from gearcad.core.tooth_data import tooth_data
    report["tooth_data"] = tooth_data(ctx.analysis)
    mod = ctx.analysis.modification
    if mod is not None and mod.any:
        from gearcad.checks.axial import axial_table, modification_record, resolved_for

        _, how, _ = resolved_for(ctx.analysis)
        report["modification"] = modification_record(
            d, ctx.analysis.cs, mod, how,
            axial_table(d, ctx.analysis.cs, mod, angles=s.angles, cup_length=s.cup_length))
    if res.get("loaded") is not None:
        from gearcad.engineering.load import loaded_section

        report["loaded"] = loaded_section(res["loaded"])
    parts = res.get("parts")
    if parts is not None:
        pc = parts["check"]
        report["parts_check"] = {
            "sections": list(pc.sections), "z": list(pc.z), "factors": list(pc.factors),
            "coning": pc.coning, "band": pc.band, "deflection": dict(pc.deflection),
            "sources": dict(pc.sources), "sentence": pc.sentence(),
            "min_clearance": list(pc.min_clearance), "per_section": pc.section_summary(),
            "min_clearance_right": [float(x) for x in pc.right.min(axis=(1, 2))],
            "min_clearance_left": [float(x) for x in pc.left.min(axis=(1, 2))],
            "angles": int(len(pc.theta)), "teeth": int(len(pc.teeth)),
            "time_s": pc.time_s, "timings_s": {**pc.timings, **parts["seconds"]}}
    return report


def plot_sections(rows: list[dict], tolerance: float, band, path, title: str):
    """The smallest clearance per section along the face width: the 2D engine and the mesh
    check of the built parts side by side, the tolerance and the band."""
    from gearcad.pictures.mesh_animation import plot_sections as _plot

    return _plot(rows, tolerance, band, path, title)


def write_assembly(motion: dict, path) -> dict:
    """``assembly.glb``: the assembly as it runs over one lobe of the WG turn
    (:mod:`gearcad.checks.assembly_motion`, written by :mod:`gearcad.pictures.gltf`); returns
    what ``report.json`` says of it (its file, size, keyframes and how closely its rigid tooth
    poses follow the check's field, mm)."""
    from gearcad.checks.assembly_motion import scene
    from gearcad.pictures.gltf import write_glb

    path = write_glb(path, **scene(motion))
    return {"file": path.name, "bytes": path.stat().st_size,
            "keyframes": int(len(motion["times"])), "seconds": float(motion["times"][-1]),
            "wg_turn": float(motion["theta"][-1]),
            "residual": {k: float(v) for k, v in motion["residual"].items()}}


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
        if res.get("loaded") is not None:
            from gearcad.engineering.load import plot_loaded

            figs["loaded"] = plot_loaded(res["loaded"], tmp / "loaded.png")
        rows = report["summary"]["face_width"]
        figs["sections"] = plot_sections(rows, r.tolerance, report["summary"].get("band"),
                                         tmp / "sections.png",
                                         f"Smallest clearance along the face width: {name}")
        parts = res.get("parts")
        if parts is not None and parts.get("frames") is not None:
            from gearcad.pictures.mesh_animation import write_animation

            figs["animation"] = write_animation(
                parts["frames"], parts["check"], tmp / "mesh_animation.gif",
                f"Teeth in mesh over one lobe, built parts: {name}")
        if parts is not None and parts.get("assembly") is not None:
            report["assembly"] = write_assembly(parts["assembly"], tmp / "assembly.glb")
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
    if "assembly" in report:
        report["paths"]["assembly"] = str(target / report["assembly"]["file"])
    ctx.say(f"  wrote {target / 'report.html'}, report.json and {len(figs)} pictures")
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
    mod = None
    if "modification" in (design.parts or {}):
        from gearcad.checks.axial import with_resolved_modification

        # the law of axial = "auto" comes from the 2D engine per section; the parts built
        # for the mesh check carry it
        analysis = with_resolved_modification(analysis)
        mod = analysis.modification
    if mod is not None and mod.any:
        from gearcad.checks.axial import nominal_section_engine

        # the nominal section as modified (allowance and relief act there too)
        engine = nominal_section_engine(design, analysis.profile, analysis.cs)
    else:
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
              sections: int | None = None, settings: CheckSettings | None = None,
              built: dict | None = None, fs_step=None, cs_step=None) -> dict:
    """All meshing checks of ``design`` into ``out_dir/check/``; returns the report dict
    (``report["paths"]`` lists the files written). ``coning``: None (template or the linear
    cup model), False (the nominal section only) or three w0 factors (front, middle, rear).
    ``settings``: already resolved settings (:func:`gearcad.checks.settings.resolve_settings`;
    the keywords before are then unused). ``built``, ``fs_step``, ``cs_step``: where the mesh
    check takes its parts from (:mod:`gearcad.checks.parts_job`; default: built anew)."""
    t0 = time.perf_counter()
    if settings is None:
        settings = resolve_settings(design, cs_principle, run_3d, samples, coning,
                                    angles=angles, angles_3d=angles_3d,
                                    tessellation=tessellation, contact_tol=contact_tol,
                                    backlash_teeth=backlash_teeth, cup_length=cup_length,
                                    sections=sections)
    ctx, report = evaluate(design, settings, analysis, progress, built=built,
                           fs_step=fs_step, cs_step=cs_step)
    write_report(ctx, report, out_dir)
    report["timings_s"]["total"] = time.perf_counter() - t0
    return report


def start_parts_job(settings: CheckSettings, built: dict | None = None, fs_step=None,
                    cs_step=None, parallel: bool = True, handover=None):
    """The mesh check of the built parts, started now beside what follows (None where the
    settings skip it): :func:`gearcad.checks.parts_job.start` (``handover``: the folder the
    solids worker hands its parts over in)."""
    if not settings.run_3d:
        return None
    from gearcad.checks import parts_job

    return parts_job.start(settings, built, fs_step, cs_step, parallel=parallel,
                           handover=handover)


def evaluate(design: Design, settings: CheckSettings, analysis=None,
             progress: Callable[[str], None] | None = print,
             contact=None, *, parts_job=None, built: dict | None = None, fs_step=None,
             cs_step=None) -> tuple[CheckContext, dict]:
    """Run every stage; returns the context and the report as data (nothing written yet:
    :func:`write_report` writes it). ``contact``: the contact quantities of ``analysis``
    where they are already had. ``parts_job``: the mesh check already started
    (:func:`start_parts_job`; the analysis is sent to it once, here or before); else one is started here, before
    the analysis, with the parts from ``built``, ``fs_step`` and ``cs_step``."""
    t0 = time.perf_counter()
    own = parts_job is None
    job = start_parts_job(settings, built, fs_step, cs_step) if own else parts_job
    try:
        ctx = prepare(design, settings, analysis, progress, contact)
        if job is not None:
            job.send_analysis(ctx.analysis)
            ctx.parts_job = job
        run_stages(ctx)
    finally:
        if own and job is not None:
            job.close()
    report = report_dict(ctx)
    ctx.timings["total"] = time.perf_counter() - t0
    report["timings_s"] = dict(ctx.timings)
    return ctx, report


def verdict_lines(report: dict) -> list[str]:
    """What the console shows at the end of a check: every warning, the smallest clearance of
    each section of the face width (2D engine and mesh check), the mesh check's status and,
    last, the verdict with its depth and where."""
    s = report["summary"]
    out = [f"  warning: {w}" for w in report.get("warnings", [])]
    for row in s.get("face_width", []):
        c2, cm = row.get("clearance_2d"), row.get("clearance_mesh")
        out.append(f"  section {row['section']}: 2D "
                   + ("-" if c2 is None else f"{c2 * 1e3:+.3f} um") + ", mesh check "
                   + ("-" if cm is None else f"{cm * 1e3:+.3f} um")
                   + (" (differ beyond the band)" if row.get("disagrees") else ""))
    out.append(f"  mesh check of the built parts: {s.get('parts_check', 'not run')}")
    out.append(("VERDICT: interferes. " if s["verdict"] == INTERFERES else
                "VERDICT: meshes. ") + s["verdict_text"])
    return out


def exit_status(report: dict) -> int:
    """0 when the set meshes, 3 when it interferes beyond the tolerance."""
    return 3 if report["summary"]["verdict"] == INTERFERES else 0
