"""The modified flexspline along its face width: the exact 2D engine per axial section, and the
automatic axial law (docs/theory.md, "Tooth modifications").

Each section ``zeta`` (mm from the nominal section towards the front, the open end of the cup)
gets its own FS tooth (:func:`gearcad.core.modification.section_profile`: radial shift,
thinning, tip relief) and its own ``w0`` from the linear coning model
(:func:`gearcad.core.modification.coning_factor`, the same factors as
:mod:`gearcad.checks.coning`), and meshes with the one CS designed for the nominal ``w0``.

``axial = "auto"`` takes as target the minimum clearance of the nominal section (allowance and
relief included) and solves, at each end face, for the radial shift that brings that section's
minimum clearance to the target; the law runs linearly from the nominal section to each end
(two tapers meeting at the nominal section), and :func:`axial_table` checks it at more levels.
numpy only.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gearcad.checks.clearance import ClearanceEngine, _fs_pieces, _take_pose, sweep
from gearcad.core.geometry2d import s1_to_s2
from gearcad.core.kinematics import make_kinematics
from gearcad.core.modification import (UM, AxialLaw, Modification, coning_factor,
                                       modification_of, section_profile)

#: the end-face shift is solved to this many mm of minimum clearance
SOLVE_TOL = 2e-5
#: levels of the table that checks a law (front to rear, end faces included)
LEVELS = 9
#: inner levels (fractions of each half) at which the automatic law is checked and steepened
INNER_LEVELS = (0.25, 0.5, 0.75)
#: clearance gained per mm of inward radial shift, about (the step that steepens a half)
CLEARANCE_PER_SHIFT = 0.5


class ModifiedEngine(ClearanceEngine):
    """The clearance engine for a :class:`~gearcad.core.modification.ModifiedProfile`: with a
    tip relief, the FS side carries the chamfer (tip corner -> relief start A) between the
    half tip line and the convex arc; without one it is the engine as it is."""

    def right_clearance(self, pose, chunk: int = 8192) -> np.ndarray:
        prof = self.profile
        if not getattr(prof, "relieved", False):
            return super().right_clearance(pose, chunk)
        M = pose.psi.size
        out = np.empty(M)
        for lo in range(0, M, chunk):
            sl = slice(lo, min(M, lo + chunk))
            p = _take_pose(pose, sl)
            rim = self.rim(p.phi)
            fs = _relieved_pieces(prof, _fs_pieces(prof, rim))
            idx, q1 = self._candidates(p, fs)
            x2, y2 = s1_to_s2(q1[:, 0], q1[:, 1], p.psi[idx], p.o2[0][idx], p.o2[1][idx])
            best = np.full(p.psi.size, np.inf)
            np.minimum.at(best, idx, self.sdf(np.stack([x2, y2], axis=-1)))
            dq = self._corner_clearance(p.to_tooth(self.cs_corners), fs, rim).min(axis=0)
            out[sl] = np.minimum(best, dq)
        return out


def _relieved_pieces(prof, fs):
    """The engine's FS pieces with the half tip line ending at the tip corner and the chamfer
    down to A."""
    tc = np.asarray(prof.tip_corner)
    a = np.asarray(prof.A)
    lines = [(np.array([0.0, prof.y_tip]), tc), (tc, a)] + list(fs.lines[1:])
    ends = list(fs.ends) + [tc * np.ones((fs.ends[0].shape[0], 1))]
    return replace(fs, lines=lines, ends=ends)


def section_engine(design, cs, profile, factor: float) -> ModifiedEngine:
    var = replace(design, w0=design.w0 * float(factor))
    return ModifiedEngine(profile, cs, make_kinematics(var, "exact"))


def nominal_section_engine(design, profile, cs) -> ClearanceEngine:
    """The engine of ``design``'s nominal section: its tooth as modified where the design
    carries a modification (allowance and relief; the axial law is zero there), else
    ``profile`` as it is."""
    mod = modification_of(design) if "modification" in (design.parts or {}) else None
    if mod is not None and mod.any:
        return section_engine(design, cs, section_profile(design, mod, 0.0), 1.0)
    return ClearanceEngine(profile, cs, make_kinematics(design, "exact"))


def nominal_min_clearance(design, profile, cs, n: int = 361) -> float:
    """:func:`gearcad.checks.clearance.lobe_min_clearance` of ``design``'s nominal section
    (:func:`nominal_section_engine`: the modified tooth where the design carries one)."""
    from gearcad.checks.clearance import engine_lobe_min_clearance

    return engine_lobe_min_clearance(nominal_section_engine(design, profile, cs), n)


def section_clearance(design, cs, profile, factor: float, angles: int = 181) -> dict:
    """Minimum clearance of one section over the sweep (mm) and where it is."""
    eng = section_engine(design, cs, profile, factor)
    sw = sweep(eng, angles)
    both = sw.both
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    return {"min_clearance": float(both.min()), "worst_phi": float(sw.phi[k]),
            "worst_flank": "right" if sw.right[k] <= sw.left[k] else "left",
            "interfering_pairs": int((both < 0).sum())}


def _end_shift(design, cs, mod: Modification, zeta: float, target: float, angles: int,
               cup_length) -> tuple[float, int]:
    """Radial shift of the end section at ``zeta`` (no axial thinning) that brings its minimum
    clearance to ``target``: secant steps from the coning displacement, safeguarded."""
    f = float(coning_factor(design, zeta, cup_length))

    def g(x):
        prof = section_profile(design, mod, zeta, AxialLaw(shift_front=x / zeta if zeta > 0 else 0,
                                                           shift_rear=-x / zeta if zeta < 0 else 0,
                                                           zeta_front=max(zeta, 0.0),
                                                           zeta_rear=max(-zeta, 0.0)))
        return section_clearance(design, cs, prof, f, angles)["min_clearance"] - target

    x0, g0 = 0.0, g(0.0)
    evals = 1
    if g0 >= -SOLVE_TOL:
        return 0.0, evals
    x1 = -abs(f - 1.0) * design.w0
    g1 = g(x1)
    evals += 1
    for _ in range(12):
        if abs(g1) <= SOLVE_TOL:
            break
        slope = (g1 - g0) / (x1 - x0) if x1 != x0 else -0.5
        if slope >= 0:
            slope = -0.5
        x0, g0 = x1, g1
        x1 = x1 - g1 / slope
        g1 = g(x1)
        evals += 1
    if g1 < 0:   # land on the safe side of the target
        x1 -= (-g1 + SOLVE_TOL / 2) / 0.5 if abs(g1) > SOLVE_TOL else 0.0
    return x1, evals


def auto_law(design, cs, mod: Modification, angles: int = 181, cup_length=None) -> dict:
    """The automatic axial law (module docstring): the law, the target and the end shifts."""
    nominal = section_clearance(design, cs, section_profile(design, mod, 0.0, AxialLaw()),
                                1.0, angles)
    target = nominal["min_clearance"]
    law = mod.law
    xf, nf = _end_shift(design, cs, mod, law.zeta_front, target, angles, cup_length)
    xr, nr = _end_shift(design, cs, mod, -law.zeta_rear, target, angles, cup_length)
    law = replace(law, shape="linear", shift_front=xf / law.zeta_front,
                  shift_rear=xr / law.zeta_rear, thinning_front=0.0, thinning_rear=0.0)
    # more levels: sections inside each half that fall short of the target steepen that half
    evals = 1 + nf + nr
    got = {}
    for side, end in (("front", law.zeta_front), ("rear", -law.zeta_rear)):
        worst = (0.0, None)
        for frac in INNER_LEVELS:
            zeta = frac * end
            f = float(coning_factor(design, zeta, cup_length))
            c = section_clearance(design, cs, section_profile(design, mod, zeta, law), f,
                                  angles)["min_clearance"]
            evals += 1
            if target - c > worst[0]:
                worst = (target - c, zeta)
        if worst[1] is not None and worst[0] > SOLVE_TOL:
            got[side] = worst[0] / (CLEARANCE_PER_SHIFT * abs(worst[1]))
    law = replace(law, shift_front=law.shift_front - got.get("front", 0.0),
                  shift_rear=law.shift_rear - got.get("rear", 0.0))
    return {"law": law, "target": target, "evaluations": evals,
            "steepened_um_per_mm": {k: v / UM for k, v in got.items()}}


def resolved(design, cs, mod: Modification | None = None, angles: int = 181,
             cup_length=None) -> tuple[Modification, dict]:
    """The modification with its law resolved (``"auto"`` computed), and how it was found."""
    mod = modification_of(design) if mod is None else mod
    if mod.axial != "auto":
        return mod, {}
    got = auto_law(design, cs, mod, angles, cup_length)
    return replace(mod, law=got["law"], resolved=True), got


def axial_table(design, cs, mod: Modification, levels: int = LEVELS, angles: int = 181,
                cup_length=None) -> list[dict]:
    """Per axial section, front end face to rear end face: position, coning factor, the
    modification there, and the minimum clearance with it (mm)."""
    b = mod.face_width
    out = []
    for z in np.linspace(0.0, b, levels):
        zeta = float(mod.zeta(z))
        f = float(coning_factor(design, zeta, cup_length))
        prof = section_profile(design, mod, zeta)
        c = section_clearance(design, cs, prof, f, angles)
        out.append({"z_mm": float(z), "zeta_mm": zeta, "w0_factor": f,
                    "shift_um": prof.shift / UM, "thinning_um": prof.thinning / UM,
                    "min_clearance_um": c["min_clearance"] / UM,
                    "worst_phi": c["worst_phi"], "worst_flank": c["worst_flank"]})
    return out


def modification_record(design, cs, mod: Modification, how: dict, table: list[dict]) -> dict:
    """What ``design.json`` and the check report state: the modification in numbers a drawing
    can carry (um, um/mm, degrees), the residual clearance per section and the margin."""
    rec = mod.as_dict()
    if how:
        rec["auto"] = {"target_min_clearance_um": how["target"] / UM,
                       "evaluations": how["evaluations"],
                       "method": "radial shift per end face solved by the 2D engine per "
                                 "section; linear from the nominal section to each end"}
    rec["sections"] = table
    if table:
        rec["margin_um"] = min(r["min_clearance_um"] for r in table)
    return rec


__all__ = ["ModifiedEngine", "auto_law", "axial_table", "modification_record",
           "nominal_min_clearance", "nominal_section_engine", "resolved", "section_clearance",
           "section_engine"]


_RESOLVED: dict = {}
#: how each resolved modification was found (the analysis carrying it is a new object)
_HOW: dict = {}


def with_resolved_modification(analysis, angles: int = 181):
    """``analysis`` carrying its design's modification with the law resolved (``"auto"``
    computed by the 2D engine per section) in ``analysis.modification``: what the solids
    build (they sit below the checks and take the law from there)."""
    from dataclasses import replace as _replace

    mod = resolved_for(analysis, angles)[0]
    return analysis if analysis.modification is mod else _replace(analysis, modification=mod)


def resolved_for(analysis, angles: int = 181) -> tuple[Modification, dict, list[dict]]:
    """The resolved modification of an analysed design, how it was found and its per-section
    table (computed once per analysis: the build and the check share it)."""
    key = id(analysis)
    hit = _RESOLVED.get(key)
    if hit is not None and hit[0] is analysis:
        return hit[1]
    mod = analysis.modification or modification_of(analysis.design)
    if mod.resolved:
        known = _HOW.get(id(mod))
        got = (mod, known[1] if known is not None and known[0] is mod else {}, [])
    elif not mod.any:
        got = (mod, {}, [])
    else:
        mod, how = resolved(analysis.design, analysis.cs, mod, angles)
        _HOW[id(mod)] = (mod, how)
        got = (mod, how, [])
    _RESOLVED[key] = (analysis, got)
    return got
