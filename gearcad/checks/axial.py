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
The solve evaluates the sections of one coning factor on poses computed once
(:class:`SectionSweep`), and its secant steps only the poses that can hold the minimum at the
new shift (:class:`PoseBounds`); every end shift is accepted by a full sweep. numpy only.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from gearcad.checks.clearance import (ClearanceEngine, _fs_pieces, _take_pose, shared_cache,
                                     sharing, sweep, tooth_period, tooth_phi, wg_angles)
from gearcad.core.kinematics import make_kinematics
from gearcad.core.rim import rim_arcs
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

    def side_pieces(self, profile, rim):
        fs = _fs_pieces(profile, rim)
        return _relieved_pieces(profile, fs) if getattr(profile, "relieved", False) else fs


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


#: two sweep positions closer than this (rad) are one pose (:class:`SectionSweep`)
SAME_POSE = 1e-12
#: a restricted evaluation at shift ``x`` (:func:`_end_shift`) keeps the poses that can hold
#: the minimum there. A shift ``dx`` moves every point of the FS side by ``|dx|`` (the tooth
#: form and the rim move along the tooth axis), so a pose's clearance moves by at most about
#: ``|dx|``: each pose's last exact clearance ``v`` (at shift ``a``) bounds it at ``x`` within
#: ``RESTRICT_LIPSCHITZ |x - a|``, and a pose is kept unless its lower bound lies more than
#: ``RESTRICT_MARGIN`` (mm) above the least upper bound
RESTRICT_LIPSCHITZ = 1.25
RESTRICT_MARGIN = 1e-3
#: an evaluation that would keep more than this share of the poses is a full sweep
RESTRICT_SHARE = 0.5
#: the sweep's poses stop their Newton steps (table start, to rounding) once a step moves less
#: than this, rad (:meth:`gearcad.checks.clearance.ClearanceEngine.poses`)
POSE_SETTLED = 1e-8
#: a restricted minimum and the full sweep's at the same shift agree to this (mm)
AGREE = 1e-12


class _KnownPoses:
    """The kinematics :func:`gearcad.core.rim.rim_arcs` asks for the rim's mid poses, where
    they are known already (the caller's poses at ``phi + pi/z1``)."""

    def __init__(self, design, pose):
        self.design = design
        self._pose = pose

    def pose_at_phi(self, phi):
        return self._pose


class SectionSweep:
    """The sweep of :func:`section_clearance` for the sections of one coning factor (one
    ``w0``), for any FS tooth: the poses and every quantity of the engine that depends on the
    pose only (the CS circle centres, line normals and corners in S1, the rim's mid poses) are
    computed once, and each tooth is evaluated on them (:meth:`right`), at every pose or at a
    subset.

    The left side at ``phi`` is the right side at ``-phi``, and the sweep's positions (every
    tooth class at every WG angle) are symmetric about the major axis, so the two sides'
    positions are one set of poses (:attr:`phi`; positions within ``SAME_POSE`` are one),
    each evaluated once, right side. The minimum over them is the sweep's minimum to rounding.
    """

    def __init__(self, design, cs, factor: float, angles: int = 181, chunk: int = 16384):
        var = replace(design, w0=design.w0 * float(factor))
        eng = ModifiedEngine(None, cs, make_kinematics(var, "exact"))   # each call names a tooth
        self.engine, self.design, self.factor, self.chunk = eng, design, float(factor), chunk
        theta = wg_angles(design, angles)
        cls = np.unique(np.arange(design.z1) % tooth_period(design))
        red = eng.reduce(tooth_phi(design, cls, theta)).ravel()
        s = np.sort(np.concatenate([red, eng.reduce(-red)]))
        new = np.ones(s.size, bool)
        new[1:] = np.diff(s) > SAME_POSE
        self.phi = s[new]
        # each tooth's right side at its position and left side at the mirror position, as
        # poses of the set (a position within SAME_POSE of a pose is that pose: the last at
        # or below it), per tooth and WG angle; and the positions themselves
        teeth = np.arange(design.z1)
        self._tooth_phi = eng.reduce(tooth_phi(design, teeth, theta))
        pose_of = [np.searchsorted(self.phi, p, side="right") - 1
                   for p in (red, eng.reduce(-red))]
        inv = np.searchsorted(cls, teeth % tooth_period(design))
        self._sides = [p.reshape(cls.size, theta.size)[inv] for p in pose_of]
        self.poses = p0 = eng.poses(self.phi, POSE_SETTLED)
        self.mid = eng.poses(p0.phi + math.pi / design.z1, POSE_SETTLED)   # the rim's mid points
        self.frame = eng.pose_frame(p0)

    @property
    def size(self) -> int:
        return self.phi.size

    def right(self, profile, idx=None) -> np.ndarray:
        """Signed clearance (mm) of the right side of ``profile`` at the poses ``idx``
        (indices into :attr:`phi`; default all): what :meth:`ModifiedEngine.right_clearance`
        gives at these poses."""
        if idx is None and sharing():
            # every pose, in order: the chunks are views of the poses and the frame
            out = np.empty(self.size)
            for lo in range(0, self.size, self.chunk):
                i = slice(lo, min(self.size, lo + self.chunk))
                out[i] = self._right(profile, i)
            return out
        idx = np.arange(self.size) if idx is None else np.asarray(idx, dtype=np.intp)
        out = np.empty(idx.size)
        for lo in range(0, idx.size, self.chunk):
            i = idx[lo:lo + self.chunk]
            out[lo:lo + i.size] = self._right(profile, i)
        return out

    def min_clearance(self, profile) -> float:
        return float(self.right(profile).min())

    def section(self, profile) -> dict:
        """What :func:`section_clearance` says of ``profile`` on this section, from the poses:
        the minimum clearance, the position and flank where it is, the interfering pairs. Each
        tooth's right side at ``phi`` and left side (the right side at ``-phi``) read their
        poses; the same numbers to rounding (``SAME_POSE``)."""
        c = self.right(profile)
        right, left = (c[i] for i in self._sides)
        both = np.minimum(right, left)
        k = np.unravel_index(int(np.argmin(both)), both.shape)
        return {"min_clearance": float(both.min()), "worst_phi": float(self._tooth_phi[k]),
                "worst_flank": "right" if right[k] <= left[k] else "left",
                "interfering_pairs": int((both < 0).sum())}

    def _right(self, prof, i) -> np.ndarray:
        p = _take_pose(self.poses, i)
        rim = rim_arcs(_KnownPoses(self.design, _take_pose(self.mid, i)), prof, p.phi, True,
                       pose0=p)
        return self.engine.side_clearance(p, rim, prof, self.frame.take(i))


#: the section sweeps kept (:func:`section_sweep`): the automatic law's solve makes one per
#: section it evaluates, and :func:`axial_table` checks the law on the same sections
_SECTION_SWEEPS = shared_cache()
_SECTION_SWEEPS_KEPT = 12


def section_sweep(design, cs, factor: float, angles: int = 181) -> SectionSweep:
    """The :class:`SectionSweep` of ``design``'s section of coning factor ``factor``: with
    :func:`gearcad.checks.clearance.sharing`, one made before for the same design, CS, factor
    (to the bit) and angles is taken again."""
    if not sharing():
        return SectionSweep(design, cs, factor, angles)
    key = (repr(design), float(factor), int(angles))
    hit = _SECTION_SWEEPS.get(key)
    if hit is not None and hit.engine.cs is cs:
        _SECTION_SWEEPS.move_to_end(key)
        return hit
    sw = SectionSweep(design, cs, factor, angles)
    _SECTION_SWEEPS[key] = sw
    while len(_SECTION_SWEEPS) > _SECTION_SWEEPS_KEPT:
        _SECTION_SWEEPS.popitem(last=False)
    return sw


class PoseBounds:
    """What the evaluations of one end section at earlier shifts say about its poses at a new
    shift: each pose's last exact clearance ``v`` (mm) and the shift ``a`` it was computed at
    (``RESTRICT_*``). :meth:`keep` marks the poses that can hold the minimum at shift ``x``:
    every other pose's clearance there is bounded below by more than the least upper bound of
    the minimum (plus a margin)."""

    def __init__(self, x: float, clearance: np.ndarray):
        self.full_at = x                       # the shift of the full sweep it started from
        self.v = np.array(clearance, dtype=float)
        self.a = np.full(self.v.size, float(x))

    def keep(self, x: float) -> np.ndarray:
        reach = RESTRICT_LIPSCHITZ * np.abs(x - self.a)
        return self.v - reach <= np.min(self.v + reach) + RESTRICT_MARGIN

    def update(self, x: float, idx: np.ndarray, clearance: np.ndarray) -> None:
        """The exact clearances at shift ``x`` of the poses ``idx``."""
        self.v[idx] = clearance
        self.a[idx] = x


def _secant(g, x0, g0, x1, g1, steps: int = 12):
    """Secant steps on ``g`` from ``(x0, g0)``, ``(x1, g1)`` until ``|g| <= SOLVE_TOL``,
    safeguarded (a slope that is not negative is taken as -0.5). Returns the last two points
    and the number of evaluations."""
    evals = 0
    for _ in range(steps):
        if abs(g1) <= SOLVE_TOL:
            break
        slope = (g1 - g0) / (x1 - x0) if x1 != x0 else -0.5
        if slope >= 0:
            slope = -0.5
        x0, g0 = x1, g1
        x1 = x1 - g1 / slope
        g1 = g(x1)
        evals += 1
    return x0, g0, x1, g1, evals


class _Sweeps:
    """The :class:`SectionSweep` of a coning factor (each section of the solve asks once: an
    end section for all its evaluations), and the number of full sweeps made."""

    def __init__(self, design, cs, angles: int):
        self.design, self.cs, self.angles = design, cs, angles
        self.full = 0

    def __call__(self, factor: float) -> SectionSweep:
        return section_sweep(self.design, self.cs, factor, self.angles)

    def min_clearance(self, profile, factor: float) -> float:
        self.full += 1
        return self(factor).min_clearance(profile)


def _end_shift(design, cs, mod: Modification, zeta: float, target: float, angles: int,
               cup_length, sweeps: _Sweeps | None = None) -> tuple[float, int]:
    """Radial shift of the end section at ``zeta`` (no axial thinning) that brings its minimum
    clearance to ``target``: secant steps from the coning displacement, safeguarded.

    With ``sweeps`` (the fast solve) the section's poses are computed once
    (:class:`SectionSweep`) and the secant steps evaluate only the poses that can hold the
    minimum at the new shift (:class:`PoseBounds`); the end shift is accepted only when a full
    sweep at it gives the same minimum, and where it does not the steps go on with full
    sweeps. Without, every evaluation is a full :func:`section_clearance`. The two take the
    same steps to rounding."""
    f = float(coning_factor(design, zeta, cup_length))

    def profile(x):
        return section_profile(design, mod, zeta, AxialLaw(shift_front=x / zeta if zeta > 0 else 0,
                                                           shift_rear=-x / zeta if zeta < 0 else 0,
                                                           zeta_front=max(zeta, 0.0),
                                                           zeta_rear=max(-zeta, 0.0)))

    if sweeps is None:
        def g(x):
            return section_clearance(design, cs, profile(x), f, angles)["min_clearance"] - target
        full = g
    else:
        sw = sweeps(f)
        known: list = []

        def full(x):
            c = sw.right(profile(x))
            sweeps.full += 1
            known[:] = [PoseBounds(x, c)]
            return float(c.min()) - target

        def g(x):
            if not known:
                return full(x)
            keep = known[0].keep(x)
            if keep.mean() > RESTRICT_SHARE:
                return full(x)
            idx = np.flatnonzero(keep)
            c = sw.right(profile(x), idx)
            known[0].update(x, idx, c)
            return float(c.min()) - target

    x0, g0 = 0.0, full(0.0)
    evals = 1
    if g0 >= -SOLVE_TOL:
        return 0.0, evals
    x1 = -abs(f - 1.0) * design.w0
    g1 = g(x1)
    evals += 1
    x0, g0, x1, g1, n = _secant(g, x0, g0, x1, g1)
    evals += n
    if sweeps is not None and known[0].full_at != x1:
        # the solution is accepted by a full sweep; where it disagrees, full sweeps from here
        gf = full(x1)
        if abs(gf - g1) > AGREE:
            x0, g0, x1, gf, n = _secant(full, x0, g0, x1, gf)
            evals += n
        g1 = gf
    if g1 < 0:   # land on the safe side of the target
        x1 -= (-g1 + SOLVE_TOL / 2) / 0.5 if abs(g1) > SOLVE_TOL else 0.0
    return x1, evals


def auto_law(design, cs, mod: Modification, angles: int = 181, cup_length=None,
             fast: bool = True) -> dict:
    """The automatic axial law (module docstring): the law, the target and the end shifts.

    ``fast`` (the default) evaluates the sections of one coning factor on one
    :class:`SectionSweep` and solves the end shifts with restricted evaluations verified by
    full sweeps (:func:`_end_shift`); ``False`` makes every evaluation a full
    :func:`section_clearance`. The two give the same law to rounding."""
    sweeps = _Sweeps(design, cs, angles) if fast else None

    def min_clearance(prof, f):
        if sweeps is None:
            return section_clearance(design, cs, prof, f, angles)["min_clearance"]
        return sweeps.min_clearance(prof, f)

    target = min_clearance(section_profile(design, mod, 0.0, AxialLaw()), 1.0)
    law = mod.law
    xf, nf = _end_shift(design, cs, mod, law.zeta_front, target, angles, cup_length, sweeps)
    xr, nr = _end_shift(design, cs, mod, -law.zeta_rear, target, angles, cup_length, sweeps)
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
            c = min_clearance(section_profile(design, mod, zeta, law), f)
            evals += 1
            if target - c > worst[0]:
                worst = (target - c, zeta)
        if worst[1] is not None and worst[0] > SOLVE_TOL:
            got[side] = worst[0] / (CLEARANCE_PER_SHIFT * abs(worst[1]))
    law = replace(law, shift_front=law.shift_front - got.get("front", 0.0),
                  shift_rear=law.shift_rear - got.get("rear", 0.0))
    return {"law": law, "target": target, "evaluations": evals,
            "full_sweeps": evals if sweeps is None else sweeps.full,
            "steepened_um_per_mm": {k: v / UM for k, v in got.items()}}


def resolved(design, cs, mod: Modification | None = None, angles: int = 181,
             cup_length=None) -> tuple[Modification, dict]:
    """The modification with its law resolved (``"auto"`` computed), and how it was found."""
    mod = modification_of(design) if mod is None else mod
    if mod.axial != "auto":
        return mod, {}
    got = auto_law(design, cs, mod, angles, cup_length)
    return replace(mod, law=got["law"], resolved=True), got


def table_sections(mod: Modification, levels: int = LEVELS) -> list[float]:
    """``zeta`` (mm) of the table's ``levels`` sections, front end face to rear end face,
    evenly spaced. With an odd number and the nominal section inside the face width, each
    half has ``(levels - 1) / 2`` of them at fractions ``k / n`` of its length from the
    nominal section (the end face at 1), the nominal section between: the automatic law is
    solved at the end faces and checked at ``INNER_LEVELS`` of each half, and the table of 9
    meets those sections to the bit."""
    law = mod.law
    front, rear = float(law.zeta_front), float(law.zeta_rear)
    if levels % 2 == 1 and levels >= 3 and front >= 0 and rear >= 0 and front + rear > 0:
        n = (levels - 1) // 2
        return ([k / n * front for k in range(n, 0, -1)] + [0.0]
                + [k / n * -rear for k in range(1, n + 1)])
    return [float(mod.zeta(z)) for z in np.linspace(0.0, mod.face_width, levels)]


def axial_table(design, cs, mod: Modification, levels: int = LEVELS, angles: int = 181,
                cup_length=None) -> list[dict]:
    """Per axial section (:func:`table_sections`), front end face to rear end face: position,
    coning factor, the modification there, and the minimum clearance with it (mm). With
    :func:`gearcad.checks.clearance.sharing`, each section is evaluated on the poses of its
    :class:`SectionSweep` (those of the automatic law's solve where it made them): the
    numbers of :func:`section_clearance` to rounding."""
    out = []
    for zeta in table_sections(mod, levels):
        z = float(mod.nominal_z - zeta)
        f = float(coning_factor(design, zeta, cup_length))
        prof = section_profile(design, mod, zeta)
        if sharing():
            c = section_sweep(design, cs, f, angles).section(prof)
        else:
            c = section_clearance(design, cs, prof, f, angles)
        out.append({"z_mm": z, "zeta_mm": zeta, "w0_factor": f,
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
           "section_engine", "section_sweep", "table_sections"]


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
