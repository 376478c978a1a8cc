"""The conjugate analysis of a design: roots, contact, regions and the fitted CS flank.

``analyze(design, principle, theory, samples)`` runs docs/theory.md sections 3-5 end to end and
returns a frozen :class:`ConjugateAnalysis` that the report, the solids and the checks use.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from gearcad.core.conjugate import CoverTest, Roots, contact_test, solve_roots
from gearcad.core.cs_flank import CSFlank, build_cs_flank
from gearcad.core.deformation import neutral_length_mismatch
from gearcad.core.design import Design, g1_residuals
from gearcad.core.errors import SolveError
from gearcad.core.geometry2d import s1_to_s2
from gearcad.core.kinematics import Kinematics, make_kinematics
from gearcad.core.profile import SEGMENTS, ToothProfile
from gearcad.core.rim import rim_arcs, rim_path_radius

#: the default CS tip circle clears the FS root path by at least this many modules
TIP_MARGIN = 0.02
#: a neutral-length mismatch above this fraction of the tooth pitch is warned about
NEUTRAL_MISMATCH_WARN = 0.1


@dataclass(frozen=True)
class ConjugateAnalysis:
    design: Design
    principle: str
    theory: str
    profile: ToothProfile
    kinematics: Kinematics
    roots: Roots
    cover: CoverTest             # the contact test of the roots (covered, depth bounds)
    contact: np.ndarray          # bool per root
    cs: CSFlank
    timings: dict = field(default_factory=dict)
    #: the design's tooth modification with its axial law resolved, where a layer above has
    #: computed it (``axial = "auto"``: gearcad.checks.axial); None: read from the design
    modification: object = None

    @property
    def cover_depth(self) -> np.ndarray:
        """Deepest cover of each root by another tooth position, mm (exact; the roots that the
        scan alone decided are refined on the first call)."""
        return self.cover.depth()

    # -----------------------------------------------------------------------------------------
    def regions(self) -> list[dict]:
        """Conjugate regions per branch and profile piece: every root, and the contact part."""
        out = []
        r = self.roots
        for br in np.unique(r.branch):
            for k, seg in enumerate(SEGMENTS):
                m = (r.branch == br) & (r.segment == k)
                if not m.any():
                    continue
                c = m & self.contact
                out.append({
                    "branch": int(br), "segment": seg, "n_roots": int(m.sum()),
                    "n_contact": int(c.sum()),
                    "phi1_min": float(r.phi1[m].min()), "phi1_max": float(r.phi1[m].max()),
                    "s_min": float(r.s[m].min()), "s_max": float(r.s[m].max()),
                    "contact_phi1_min": float(r.phi1[c].min()) if c.any() else None,
                    "contact_phi1_max": float(r.phi1[c].max()) if c.any() else None,
                    "contact_s_min": float(r.s[c].min()) if c.any() else None,
                    "contact_s_max": float(r.s[c].max()) if c.any() else None,
                })
        return out

    @property
    def flank_deviation(self) -> float:
        """Largest distance of the exact conjugate points from the CS flank as built (arcs
        and bridge), mm (:attr:`gearcad.core.cs_flank.CSFlank.flank_deviation`)."""
        return self.cs.flank_deviation

    @property
    def warnings(self) -> list[str]:
        """Everything the user should see about this analysis: the CS fit (few points,
        ill-conditioned, flank deviation above 1 um) and a neutral-length mismatch above a
        tenth of a tooth pitch (the exact principle then places the teeth out of step at
        the minor axis)."""
        out = list(self.cs.warnings)
        d = self.design
        mism = neutral_length_mismatch(self.kinematics.model)
        if abs(mism) > NEUTRAL_MISMATCH_WARN * d.pitch:
            out.append(f"the deformed neutral curve is {mism * 1e3:+.1f} um longer than 2 pi r_m "
                       f"(over a tenth of the pitch): set wave_generator.preserve_neutral_length"
                       f" = true to keep its length")
        return out

    def derived(self) -> dict:
        d, p = self.design, self.profile
        tang, dbc = g1_residuals(d.module, d.tooth)
        return {
            "r_p1": d.r_p1, "r_p2": d.r_p2, "r_m": d.r_m, "r_base": self.kinematics.model.r_base,
            "w0": d.w0, "ratio": d.ratio, "hf": d.tooth.hf,
            "l1": p.l1, "l2": p.l2, "l3": p.l3,
            "A": list(p.A), "B": list(p.B), "C": list(p.C), "D": list(p.D),
            "alpha_a": p.alpha_a, "t_D": p.t_D,
            "tangency_residual": tang, "bc_length_residual": dbc,
            "offsets_derived": d.offsets_derived, "g1_report": d.g1_report,
            "lf": d.tooth.lf, "Xf": d.tooth.Xf,
            "neutral_length_mismatch": neutral_length_mismatch(self.kinematics.model),
        }

    def conjugate_points(self) -> list[dict]:
        r = self.roots
        cols = (np.asarray(r.s, float).tolist(), np.asarray(r.segment).astype(int).tolist(),
                np.asarray(r.branch).astype(int).tolist(), np.asarray(r.phi1, float).tolist(),
                np.asarray(r.t, float).tolist(), np.asarray(r.xy[:, 0], float).tolist(),
                np.asarray(r.xy[:, 1], float).tolist(),
                np.asarray(self.contact).astype(bool).tolist(),
                np.asarray(self.cover_depth, float).tolist())
        return [{"s": s, "segment": SEGMENTS[g], "branch": b, "phi1": p, "t": t, "x": x, "y": y,
                 "contact": c, "cover_depth": d}
                for s, g, b, p, t, x, y, c, d in zip(*cols)]

    def as_dict(self) -> dict:
        return {"name": self.design.name, "principle": self.principle, "theory": self.theory,
                "units": {"length": "mm", "angle": "rad"},
                "derived": self.derived(), "regions": self.regions(),
                "cs_flank": self.cs.as_dict(), "conjugate_points": self.conjugate_points(),
                "warnings": self.warnings,
                "timings_s": self.timings}


def tooth_point_path_radius(kin: Kinematics, points, cells: int = 4001) -> np.ndarray:
    """Largest radius in S2 reached by each S1 point over one lobe (one dense scan of the
    poses for all points, then a fine scan around each maximum)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    lo, hi = kin.lobe
    t = np.linspace(lo, hi, cells)
    r2 = kin.pose(t, increasing=True).place(pts)
    k = np.argmax(np.hypot(r2[..., 0], r2[..., 1]), axis=1)
    out = np.empty(len(pts))
    for i, ki in enumerate(k):
        tt = np.linspace(t[max(ki - 1, 0)], t[min(ki + 1, cells - 1)], 2001)
        r = kin.pose(tt, increasing=True).place(pts[i:i + 1])[0]
        out[i] = np.hypot(r[:, 0], r[:, 1]).max()
    return out


def fs_root_path_radius(kin: Kinematics, profile: ToothProfile, cells: int = 2001) -> float:
    """Largest radius in S2 reached by the FS root over one lobe: the rim (the deformed
    neutral curve offset by ``ds``) and the joint E where the flank meets it
    (:mod:`gearcad.core.rim`)."""
    lo, hi = kin.lobe
    pose = kin.pose(np.linspace(lo, hi, cells), increasing=True)
    phi = pose.phi
    rim = rim_arcs(kin, profile, phi, ahead=True, pose0=pose)
    x2, y2 = s1_to_s2(rim.joint[:, 0], rim.joint[:, 1], pose.psi, pose.o2[0], pose.o2[1])
    return float(max(np.hypot(x2, y2).max(), rim_path_radius(kin, profile.tooth.ds)))


def flank_masks(roots: Roots, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which contact points make each CS arc. Concave: region 1 of the FS convex arc. Convex:
    region 2; where a design has no region-2 contact, the region-1 conjugate of the FS concave
    arc forms the lower flank instead (the FS tangent's conjugate is the transition)."""
    concave = free & (roots.branch == 1) & (roots.segment == 0)
    convex = free & ((roots.branch == 2) | ((roots.branch == 1) & (roots.segment == 2)))
    return concave, convex


def analyze(design: Design, principle: str = "exact", theory: str = "envelope",
            samples: int = 1001, cells: int | None = None) -> ConjugateAnalysis:
    if samples < 11:
        raise SolveError(f"samples = {samples}: must be at least 11")
    t0 = time.perf_counter()
    profile = ToothProfile.from_design(design)
    kin = make_kinematics(design, principle)
    s = profile.samples(samples)
    kwargs = {} if cells is None else {"cells": cells}
    roots = solve_roots(design, profile, s, principle, theory, kin=kin, **kwargs)
    t1 = time.perf_counter()
    cover = contact_test(kin, profile, roots.xy)
    covered = cover.covered
    t2 = time.perf_counter()
    # CS root and tip circles
    tip_r, tip_l = tooth_point_path_radius(kin, [profile.A, (-profile.A[0], profile.A[1])])
    fs_tip, fs_root = float(max(tip_r, tip_l)), fs_root_path_radius(kin, profile)
    root_radius = fs_tip + design.root_clearance
    free = ~covered & (roots.radius <= root_radius)
    concave_m, convex_m = flank_masks(roots, free)
    if concave_m.sum() < 3:
        raise SolveError(f"{design.name}: fewer than 3 contact points on the CS concave flank "
                         f"(region 1 of the FS convex arc); the tooth does not mesh")
    if design.cs_tip_radius is not None:
        tip_radius = design.cs_tip_radius
    else:
        lowest = float(roots.radius[convex_m if convex_m.any() else free].min())
        tip_radius = max(lowest, fs_root + TIP_MARGIN * design.module)
    contact = free & (roots.radius >= tip_radius - 1e-12)
    concave_m &= contact
    convex_m &= contact
    cs = build_cs_flank(roots.xy[concave_m], roots.xy[convex_m], roots.xy[contact], root_radius,
                        tip_radius, fs_tip, fs_root, design.z2, design.max_arc_gap,
                        exact_origin=(10 * roots.branch + roots.segment)[contact])
    t3 = time.perf_counter()
    return ConjugateAnalysis(design=design, principle=principle, theory=theory, profile=profile,
                             kinematics=kin, roots=roots, cover=cover, contact=contact,
                             cs=cs, timings={"roots": t1 - t0, "contact": t2 - t1,
                                             "flank": t3 - t2, "total": t3 - t0})


def distance_to_circle(points, center, radius) -> np.ndarray:
    pts = np.asarray(points, float)
    return np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]) - radius


def theory_agreement(a: ConjugateAnalysis) -> float:
    """Largest difference of the roots between the envelope and kinematic forms, rad."""
    other = "kinematic" if a.theory == "envelope" else "envelope"
    r = solve_roots(a.design, a.profile, np.unique(a.roots.s), a.principle, other,
                    kin=a.kinematics)
    if len(r) != len(a.roots):
        return math.inf
    return float(np.max(np.abs(np.sort(r.t) - np.sort(a.roots.t))))
