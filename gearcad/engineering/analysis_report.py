"""The conjugate analysis as a readable summary and as JSON, with the contact quantities."""

from __future__ import annotations

import math

import numpy as np

from gearcad.core.analysis import ConjugateAnalysis
from gearcad.engineering.contact import contact_quantities


def summary(a: ConjugateAnalysis, agreement: float | None = None, cq=None) -> str:
    d = a.derived()
    um = 1e3
    lines = [f"gearcad analyze: {a.design.name}  ({a.principle} principle, {a.theory} theory, "
             f"{len(np.unique(a.roots.s))} samples)",
             "units: mm and rad (degrees only where marked)", "",
             "derived",
             f"  r_p1 = {d['r_p1']:.5f}   r_m = {d['r_m']:.5f}   base radius = {d['r_base']:.6f}"
             f"   w0 = {d['w0']:.5f}   ratio = {d['ratio']:.3f}",
             f"  l1 = {d['l1']:.5f}   l2 = {d['l2']:.5f}   l3 = {d['l3']:.5f}",
             f"  A = ({d['A'][0]:.5f}, {d['A'][1]:.5f})  B = ({d['B'][0]:.5f}, {d['B'][1]:.5f})"
             f"  C = ({d['C'][0]:.5f}, {d['C'][1]:.5f})  D = ({d['D'][0]:.5f}, {d['D'][1]:.5f})",
             f"  tangency residual = {d['tangency_residual']:+.3e}   |BC| - hl = "
             f"{d['bc_length_residual']:+.3e}"
             + ("   (offsets derived: lf {:+.3e}, Xf {:+.3e} from the template)".format(
                 d["g1_report"].get("delta_lf", 0.0), d["g1_report"].get("delta_Xf", 0.0))
                if d["offsets_derived"] else ""),
             f"  neutral-length mismatch = {d['neutral_length_mismatch']:+.4e} mm "
             f"({d['neutral_length_mismatch'] / (2 * math.pi * d['r_m']) * 1e6:+.2f} ppm)"]
    if agreement is not None:
        lines.append(f"  envelope vs kinematic roots: max |dt| = {agreement:.2e} rad")
    lines += ["", "conjugate regions (branch 1 near the major axis; phi1 in rad)",
              "  br segment  roots  contact  phi1 range (all)       phi1 range (contact)"]
    for r in a.regions():
        c = (f"{r['contact_phi1_min']:8.5f} .. {r['contact_phi1_max']:8.5f}"
             if r["n_contact"] else "      none")
        lines.append(f"  {r['branch']:>2} {r['segment']:<8} {r['n_roots']:>5}  {r['n_contact']:>7}"
                     f"  {r['phi1_min']:8.5f} .. {r['phi1_max']:8.5f}   {c}")
    cs = a.cs
    lines += ["", "CS flank (S2, right side of tooth space 0): fitted arcs"]
    for name, fit in (("concave", cs.concave), ("convex", cs.convex)):
        if fit is None:
            lines.append(f"  {name:<8} none (no region-2 contact)")
            continue
        lines.append(f"  {name:<8} centre ({fit.center[0]:.5f}, {fit.center[1]:.5f})  R = "
                     f"{fit.radius:.5f}  rms = {fit.rms * um:.3f} um  max = "
                     f"{fit.max_deviation * um:.3f} um  n = {fit.n_points}  cond = {fit.cond:.0f}"
                     f"  sigma_R = {fit.sigma_radius * um:.2f} um"
                     + ("  [ill-conditioned: short arc]" if fit.ill_conditioned else ""))
    lines += [f"  joint: {cs.gap_kind}" + (f", arcs miss by {cs.gap * um:.3f} um" if cs.gap else ""),
              f"  root circle R = {cs.root_radius:.5f} (FS tip path {cs.fs_tip_path_radius:.5f})"
              f"   tip circle R = {cs.tip_radius:.5f} (FS root path {cs.fs_root_path_radius:.5f})"]
    lines.append(f"  exact contact points to the fitted flank: max {cs.flank_deviation * um:.3f} um")
    lines += [f"  warning: {w}" for w in cs.warnings]
    cq = cq if cq is not None else contact_quantities(a)
    lines += ["", "contact (Hertz line contact, Dowson-Higginson film; [contact] keys)"]
    for c in cq.summary():
        lines.append(f"  branch {c['branch']}: p0 max {c['p0_max_MPa']:.0f} MPa, half-width max "
                     f"{c['a_max_mm'] * 1e3:.1f} um, R min {c['R_min_mm']:.3f} mm, film min "
                     f"{c['h_min_min_mm'] * 1e3:.3f} um (ratio {c['film_ratio_min']:.2f}), "
                     f"slide/roll max {c['slide_to_roll_max']:.2f}")
    lines += [f"  warning: {w}" for w in cq.warnings]
    lines.append(f"time: {a.timings['total'] * 1e3:.0f} ms (roots {a.timings['roots'] * 1e3:.1f} ms,"
                 f" contact test {a.timings['contact'] * 1e3:.1f} ms)")
    return "\n".join(lines)


def contact_summary(cq) -> dict:
    """The JSON form of :func:`gearcad.contact.contact_quantities`."""
    return {"per_branch": cq.summary(), "warnings": list(cq.warnings),
            "points": [{"s": float(cq.s[i]), "branch": int(cq.branch[i]), "R": float(cq.R[i]),
                        "a": float(cq.a[i]), "p0_MPa": float(cq.p0[i]),
                        "h_min": float(cq.h_min[i]), "film_ratio": float(cq.film_ratio[i]),
                        "u_entrain": float(cq.u_entrain[i]), "u_slide": float(cq.u_slide[i])}
                       for i in range(len(cq.s))],
            "units": "mm, N, MPa, mm/s"}


def analysis_record(a: ConjugateAnalysis, agreement: float | None = None, cq=None) -> dict:
    """``analysis.json``: the analysis, the envelope-kinematic agreement and the contact
    quantities."""
    data = a.as_dict()
    data["theory_agreement_rad"] = agreement
    data["contact_quantities"] = contact_summary(cq if cq is not None else contact_quantities(a))
    return data
