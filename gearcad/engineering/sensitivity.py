"""Sensitivity of the CS flank to tooth tolerances (docs/theory.md section 7).

For each FS tooth parameter (and ``w0``) moved by its tolerance, how the fitted CS arcs, the
conjugate region and the flank itself move: central differences with the tolerance as the
step, and a Monte Carlo run over the whole tolerance set (uniform within +-tolerance, seeded).

The flank shift is measured where it matters, on the nominal flank: points along the working
span of each nominal fitted arc are compared with the perturbed arc, signed so that a positive
shift means CS material grew there (less backlash).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gearcad.core.analysis import ConjugateAnalysis, analyze, flank_masks
from gearcad.core.design import Design, derive_g1_offsets
from gearcad.core.schema import DEFAULT_TOLERANCES
from gearcad.core.errors import GearcadError

def tolerances_from_design(design: Design) -> dict:
    t = dict(design.parts.get("tolerances") or {})
    if not t:
        return dict(DEFAULT_TOLERANCES)
    out = {k: t[k] for k in DEFAULT_TOLERANCES if k != "delta_L"}
    out["delta_L"] = math.radians(t["delta_L_deg"])
    return out


def perturbed(design: Design, keep_g1: bool = True, **delta) -> Design:
    """The design with parameters moved by ``delta``. With ``keep_g1`` the concave centre
    (lf, Xf) is re-derived so that the perturbed tooth is still G1: a tooth made to other
    dimensions is still a smooth tooth, not one with a kink at B."""
    tooth = design.tooth
    tkw = {k: getattr(tooth, k) + v for k, v in delta.items() if k != "w0"}
    t = replace(tooth, **tkw)
    if keep_g1:
        t0 = derive_g1_offsets(design.module, tooth)
        t = derive_g1_offsets(design.module, t)
        # keep the nominal tooth's own (rounded) offsets as the reference: move Of by the
        # change that G1 requires, not to the exact-G1 position of the nominal set
        t = replace(t, lf=tooth.lf + (t.lf - t0.lf), Xf=tooth.Xf + (t.Xf - t0.Xf))
    d = replace(design, tooth=t)
    if "w0" in delta:
        d = replace(d, w0=design.w0 + delta["w0"])
    return d


def _flank_mask(a: ConjugateAnalysis, part: str) -> np.ndarray:
    """The contact points behind a CS arc (the same choice as :func:`gearcad.core.analysis.analyze`)."""
    concave, convex = flank_masks(a.roots, a.contact)
    return concave if part == "concave" else convex


def _flank_points(a: ConjugateAnalysis, part: str) -> np.ndarray:
    return a.roots.xy[_flank_mask(a, part)]


def _angles(pts, center):
    return np.arctan2(pts[:, 1] - center[1], pts[:, 0] - center[0])


def flank_shift(nominal: ConjugateAnalysis, other: ConjugateAnalysis, n: int = 41) -> dict:
    """Signed shift (mm) of each fitted CS arc, positive where CS material grew: measured at
    points of the nominal arc inside both working spans (no extrapolated arc is judged)."""
    out = {}
    for part, sign in (("concave", 1.0), ("convex", -1.0)):
        f0, f1 = getattr(nominal.cs, part), getattr(other.cs, part)
        if f0 is None or f1 is None:
            continue
        a0 = _angles(_flank_points(nominal, part), f0.center)
        g = np.linspace(a0.min(), a0.max(), n)
        pts = np.column_stack([f0.center[0] + f0.radius * np.cos(g),
                               f0.center[1] + f0.radius * np.sin(g)])
        a1 = _angles(_flank_points(other, part), f1.center)
        inside = (_angles(pts, f1.center) >= a1.min()) & (_angles(pts, f1.center) <= a1.max())
        if not inside.any():
            continue
        pts = pts[inside]
        d = sign * (np.hypot(pts[:, 0] - f1.center[0], pts[:, 1] - f1.center[1]) - f1.radius)
        out[part] = {"max": float(d.max()), "min": float(d.min()), "mean": float(d.mean())}
    return out


def exact_shift(nominal: ConjugateAnalysis, other: ConjugateAnalysis, part: str) -> float:
    """Mean signed shift (mm) of the exact conjugate flank, positive where CS material grew:
    each perturbed contact point against the nearest nominal one, along its common normal."""
    r0, r1 = nominal.roots, other.roots
    m0 = _flank_mask(nominal, part)
    m1 = _flank_mask(other, part)
    if m0.sum() < 2 or m1.sum() < 2:
        return math.nan
    p0, n0, p1 = r0.xy[m0], r0.normal[m0], r1.xy[m1]
    k = np.argmin(np.hypot(p1[:, None, 0] - p0[None, :, 0], p1[:, None, 1] - p0[None, :, 1]),
                  axis=1)
    d = -np.sum((p1 - p0[k]) * n0[k], axis=1)
    inner = (k > 0) & (k < len(p0) - 1)   # nearest point not at an end: no extrapolation
    return float(np.mean(d[inner])) if inner.any() else math.nan


def _outputs(nominal: ConjugateAnalysis, a: ConjugateAnalysis) -> dict:
    reg = {(g["branch"], g["segment"]): g for g in a.regions()}
    c1 = reg.get((1, "convex"), {})
    shift = flank_shift(nominal, a)
    return {
        "concave_radius": a.cs.concave.radius,
        "convex_radius": a.cs.convex.radius if a.cs.convex else math.nan,
        "concave_shift_mean": shift.get("concave", {}).get("mean", math.nan),
        "convex_shift_mean": shift.get("convex", {}).get("mean", math.nan),
        "concave_exact_shift": exact_shift(nominal, a, "concave"),
        "convex_exact_shift": exact_shift(nominal, a, "convex"),
        "region1_phi1_min": c1.get("contact_phi1_min") or math.nan,
        "region1_phi1_max": c1.get("contact_phi1_max") or math.nan,
        "cs_tip_radius": a.cs.tip_radius,
    }


@dataclass(frozen=True)
class Sensitivity:
    nominal: dict
    tolerances: dict
    derivatives: dict          # parameter -> output -> d(output)/d(parameter)
    effect: dict               # parameter -> output -> change at +tolerance (derivative * tol)
    monte_carlo: dict          # output -> {mean, std, min, max, n}
    failed: dict               # parameter -> why its perturbed design did not solve

    def as_dict(self) -> dict:
        return {"nominal": self.nominal, "tolerances": self.tolerances,
                "derivatives": self.derivatives, "effect_at_tolerance": self.effect,
                "monte_carlo": self.monte_carlo, "failed": self.failed,
                "units": "mm and rad; shifts in mm, positive where CS material grows"}


def sensitivity(design: Design, principle: str = "exact", samples: int = 401,
                tolerances: dict | None = None, monte_carlo: int = 0, seed: int = 1,
                progress=None, measure=None) -> Sensitivity:
    """Central differences over ``tolerances`` and (``monte_carlo``) uniform draws within
    them. ``measure(nominal, perturbed)``: more outputs (a dict) of each perturbed analysis,
    for example the toleranced FS's minimum clearance against the nominal CS."""
    tol = dict(tolerances_from_design(design) if tolerances is None else tolerances)
    nominal = analyze(design, principle, "envelope", samples)

    def outputs_of(nom, a):
        return {**_outputs(nom, a), **(measure(nom, a) if measure is not None else {})}

    base = outputs_of(nominal, nominal)
    deriv, effect, failed = {}, {}, {}
    for k, (name, step) in enumerate(tol.items(), 1):
        if progress:
            progress(f"  [{k}/{len(tol)}] {name} +- {step:g}")
        try:
            hi = outputs_of(nominal, analyze(perturbed(design, **{name: step}), principle,
                                           "envelope", samples))
            lo = outputs_of(nominal, analyze(perturbed(design, **{name: -step}), principle,
                                           "envelope", samples))
        except GearcadError as exc:
            failed[name] = str(exc)
            hi = lo = {o: math.nan for o in base}
        deriv[name] = {o: (hi[o] - lo[o]) / (2 * step) for o in base}
        effect[name] = {o: deriv[name][o] * step for o in base}
    mc: dict = {}
    if monte_carlo:
        rng = np.random.default_rng(seed)
        rows = []
        for i in range(monte_carlo):
            delta = {n: rng.uniform(-s, s) for n, s in tol.items()}
            try:
                rows.append(outputs_of(nominal, analyze(perturbed(design, **delta), principle,
                                                      "envelope", samples)))
            except GearcadError:  # a drawn design may not mesh: counted below
                pass
            if progress and (i + 1) % 10 == 0:
                progress(f"  Monte Carlo {i + 1}/{monte_carlo}")
        for o in base:
            v = np.array([r[o] for r in rows], dtype=float)
            v = v[np.isfinite(v)]
            mc[o] = ({"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
                      "min": float(v.min()), "max": float(v.max()), "n": int(v.size),
                      "values": v.tolist()}
                     if v.size else {"n": 0})
        mc["failed"] = monte_carlo - len(rows)
    return Sensitivity(nominal=base, tolerances=tol, derivatives=deriv, effect=effect,
                       monte_carlo=mc, failed=failed)
