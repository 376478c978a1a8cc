"""Mesh check of the built parts over the face width (docs/theory.md section 6, "Mesh check
of the built parts").

The FS and the CS are taken **as built**: the B-rep solids of :mod:`gearcad.solids` (the ones
written to the STEP files, whatever the CS flank) or solids read from STEP files
(:mod:`gearcad.checks.parts_input`). Around FS tooth 0 and CS spaces -1 .. 1 their tooth faces
are tessellated (:mod:`gearcad.checks.part_sections`) and cut at the axial sections. In each
section:

- every FS vertex is moved by the FS deformation field of that section: the cup's coning
  scales ``w0`` along the face width (the linear model of :mod:`gearcad.checks.coning`, the
  factor interpolated linearly between front, middle and rear), and the exact kinematics of
  that ``w0`` places the vertex. A vertex of the tooth (within the polar angle of the root
  point D of the design, about the tooth axis) rides with the tooth: the radial and tangential
  displacement of the neutral curve at the tooth axis and the rotation of its normal, applied
  rigidly (the teeth ride on the neutral curve as rigid bodies, section 6). A vertex of the
  root between two teeth rides with the rim: the neutral point at its own undeformed angle,
  offset along the deformed normal by the vertex's height above the neutral circle, at the
  same instant;
- the clearance of each flank of the tooth at each position ``phi`` on the lobe comes from
  the two section polylines (:mod:`gearcad.checks.polyline_distance`): their distance where
  they do not cross, minus the depth of the deepest vertex of one inside the other where they
  do. Positions are those of the check's teeth at its WG angles (tooth ``i`` at WG turn
  ``theta`` stands at ``phi = 2 pi i / z1 + (z2/z1) theta``, reduced to the lobe); each
  distinct position is computed once. The values come from a compiled kernel
  (:func:`_side_clearance_compiled`, numba: every vertex measured exactly against the blocks
  of the other polyline that can hold its nearest segment), or without numba from an indexed
  search (:func:`_side_clearance_fast`, exact); the full block filter
  (:func:`_side_clearance`) is the reference path all are tested against.

The **band**: each section polyline lies within its mesh's deflection of the part's section
(the deformed rim polylines within that times the rim's change of curvature), so a mesh
clearance differs from the exact clearance of the same two parts by at most the sum, the band
(:attr:`PartsCheck.band`, at most 0.1 um at the default deflection).

The OCP imports are local (the tessellation); the rest is numpy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from gearcad.checks import part_sections as PS
from gearcad.checks.clearance import tooth_period, wg_angles
from gearcad.checks.coning import coning_factors
from gearcad.checks.polyline_distance import (_segment_pairs, block_deviation, blocks,
                                              signed_distance_blocked)
from gearcad.core.kinematics import ExactKinematics
from gearcad.core.rim import root_joint

#: default number of axial sections: front (open end of the cup), middle and rear
LEVELS = 3
#: default WG angles over one lobe period of the tooth pattern
ANGLES = 37
#: coarse blocks of the distance filter (segments)
BLOCK = 8
#: vertices per block of the fast path's prefilter
BLOCK_FAST = 12
#: mm: the band the default deflection must keep
MAX_BAND = 1e-4


@dataclass(frozen=True)
class Worst:
    """Where the mesh check found its smallest clearance."""

    section: str
    z: float               # mm from the open end (front)
    tooth: int
    flank: str             # "right" or "left"
    theta: float           # WG turn relative to the CS, rad
    phi: float             # the tooth's undeformed position on the lobe, rad
    clearance: float       # mm (negative: interference)

    @property
    def depth(self) -> float:
        """Penetration depth, mm (0 where clear)."""
        return max(0.0, -self.clearance)


@dataclass(frozen=True)
class PartsCheck:
    """Result of :func:`check_parts`. Arrays are (sections, teeth, angles) unless noted."""

    sections: tuple[str, ...]
    z: tuple[float, ...]             # mm from the front (the open end of the cup)
    factors: tuple[float, ...]       # w0 factor of each section
    coning: bool
    teeth: np.ndarray                # (teeth,)
    theta: np.ndarray                # (angles,) rad
    phi: np.ndarray                  # (teeth, angles) reduced positions, rad
    right: np.ndarray                # signed clearance of the right flank, mm
    left: np.ndarray
    band: float                      # mm
    deflection: dict                 # {"flexspline": mm, "circular_spline": mm}
    sources: dict                    # {"flexspline": "built" | path, ...}
    time_s: float
    timings: dict = field(default_factory=dict)

    @property
    def both(self) -> np.ndarray:
        return np.minimum(self.right, self.left)

    @property
    def min_clearance(self) -> tuple[float, ...]:
        """Smallest clearance of each section, mm."""
        return tuple(float(x) for x in self.both.min(axis=(1, 2)))

    @property
    def worst(self) -> Worst:
        b = self.both
        s, i, j = np.unravel_index(int(np.argmin(b)), b.shape)
        flank = "right" if self.right[s, i, j] <= self.left[s, i, j] else "left"
        return Worst(section=self.sections[s], z=self.z[s], tooth=int(self.teeth[i]),
                     flank=flank, theta=float(self.theta[j]), phi=float(self.phi[i, j]),
                     clearance=float(b[s, i, j]))

    def section_summary(self) -> list[dict]:
        out = []
        for s, name in enumerate(self.sections):
            b = self.both[s]
            i, j = np.unravel_index(int(np.argmin(b)), b.shape)
            out.append({"section": name, "z": self.z[s], "factor": self.factors[s],
                        "min_clearance": float(b.min()),
                        "max_penetration": float(max(0.0, -b.min())),
                        "worst_tooth": int(self.teeth[i]),
                        "worst_theta": float(self.theta[j]),
                        "worst_flank": "right" if self.right[s, i, j] <= self.left[s, i, j]
                        else "left",
                        "interfering_pairs": int((b < 0).sum())})
        return out

    def sentence(self) -> str:
        w = self.worst
        where = (f"{w.section} section (z = {w.z:.3g} mm), tooth {w.tooth}, {w.flank} flank, "
                 f"WG angle {math.degrees(w.theta):.3f} deg")
        if w.clearance < 0:
            # the verdict judges the depth against the tolerance; here it is only a depth
            return (f"the built parts penetrate {w.depth * 1e3:.2f} um deep at the {where} "
                    f"(band {self.band * 1e3:.3f} um)")
        return (f"the built parts mesh: least clearance {w.clearance * 1e3:.2f} um at the "
                f"{where} (band {self.band * 1e3:.3f} um)")


# ---------------------------------------------------------------------------------------------
# the parts' sections


@dataclass(frozen=True)
class PartSections:
    """The section polylines of the FS tooth (S1 of tooth 0, ordered from the right end M to
    the left end M', material on the left) and of the CS window (S2 of space 0, from -x to
    +x), per section, with the meshes' deflections."""

    z: tuple[float, ...]
    fs: tuple[np.ndarray, ...]
    cs: tuple[np.ndarray, ...]
    fs_deflection: float
    cs_deflection: float
    face_width: float
    front: float                     # z of the front end of the teeth, mm


def _drop_collinear(line: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Remove repeated vertices and vertices within ``tol`` of the chord of their neighbours
    (the cuts of a prism's diagonal mesh edges lie on its chords): the same polyline."""
    keep = np.r_[True, np.hypot(*np.diff(line, axis=0).T) > PS.SAME_POINT]
    line = line[keep]
    out = [line[0]]
    for k in range(1, len(line) - 1):
        a, b, c = out[-1], line[k], line[k + 1]
        d = c - a
        n = math.hypot(d[0], d[1])
        if n > 0 and abs(d[0] * (b[1] - a[1]) - d[1] * (b[0] - a[0])) / n < tol \
                and 0 < (b - a) @ d < n * n:
            continue
        out.append(b)
    out.append(line[-1])
    return np.array(out)


def part_mesh(design, role: str, shape, band: tuple[float, float],
              deflection: float = PS.DEFLECTION) -> PS.LocalMesh:
    """The tessellated tooth faces of one part near the +y axis (:func:`PS.local_mesh`): FS
    tooth 0 or CS spaces -1 .. 1, within the radial ``band`` (root and tip radii of the
    part's teeth) widened by a quarter of the tooth height. A mesh already made is taken as
    it is."""
    if isinstance(shape, PS.LocalMesh):
        return shape
    h = design.tooth.h
    half = math.pi / design.z1 if role == "flexspline" else 1.75 * 2 * math.pi / design.z2
    return PS.local_mesh(_shape(shape), half * 1.05, band[0] - 0.25 * h, band[1] + 0.25 * h,
                         deflection, what=role.replace("_", " "))


def part_bands(analysis) -> dict:
    """The radial band (root and tip radius) of each part's teeth, mm."""
    from gearcad.solids.dims import part_dims

    dims = part_dims(analysis.design, analysis)
    return {"flexspline": (dims.flexspline.r_root, dims.flexspline.r_tip),
            "circular_spline": (analysis.cs.tip_radius, analysis.cs.root_radius)}


def part_sections(design, fs_shape, cs_shape, r_fs: tuple[float, float],
                  r_cs: tuple[float, float], levels: int = LEVELS,
                  deflection: float = PS.DEFLECTION) -> PartSections:
    """Tessellate the two solids where the teeth meet (:func:`part_mesh`; either may be a
    mesh already made) and cut them at ``levels`` sections evenly spaced over the common face
    width, front to rear (or at the given fractions of the face width from the front, a
    sequence). ``r_fs``, ``r_cs``: the radial bands (root and tip radii) of the design's
    teeth."""
    z2 = design.z2
    half_fs = math.pi / design.z1
    fm = part_mesh(design, "flexspline", fs_shape, r_fs, deflection)
    cm = part_mesh(design, "circular_spline", cs_shape, r_cs, deflection)
    lo = max(fm.z_range[0], cm.z_range[0])
    hi = min(fm.z_range[1], cm.z_range[1])
    if hi - lo < 1e-3:
        raise ValueError("the flexspline and circular spline teeth do not overlap along z")
    if np.ndim(levels):
        u = np.clip(np.asarray(levels, float), 0.0, 1.0)     # fractions front -> rear
    else:
        u = np.linspace(0.0, 1.0, levels) if levels > 1 else np.array([0.5])
    zs = lo + u * (hi - lo)
    fs_lines, cs_lines = [], []
    for z in zs:
        zc = min(max(z, lo + PS.END_INSET), hi - PS.END_INSET)
        # the tooth axis is a vertex (the sides meet there): split after dropping the
        # collinear cut points, which would take the split point too (it lies on a chord)
        f = _drop_collinear(PS.clip_window(PS.section(fm, zc, "flexspline"), half_fs))
        f = PS.split_at_axis(f)[::-1] - [0.0, design.r_m]      # M -> M', S1 of tooth 0
        c = _drop_collinear(PS.clip_window(PS.section(cm, zc, "circular spline"),
                                           1.6 * 2 * math.pi / z2))
        fs_lines.append(f)
        cs_lines.append(c)
    return PartSections(z=tuple(float(z - lo) for z in zs), fs=tuple(fs_lines),
                        cs=tuple(cs_lines), fs_deflection=fm.deflection,
                        cs_deflection=cm.deflection, face_width=float(hi - lo), front=lo)


# ---------------------------------------------------------------------------------------------
# the deformation field


class FSField:
    """The FS deformation field of one section (``w0`` times ``factor``) on the vertices of
    the FS tooth section (module docstring)."""

    def __init__(self, design, profile, factor: float, line_s1: np.ndarray):
        d = replace(design, w0=design.w0 * factor) if factor != 1.0 else design
        self.kin = ExactKinematics(d)
        self.design = d
        self.line = line_s1
        x, y = line_s1[:, 0], line_s1[:, 1] + design.r_m
        g = np.arctan2(x, y)
        e = root_joint(profile, design.r_m)       # where the tooth meets the rim
        g_d = math.atan2(e[0], e[1] + design.r_m)
        self.rim = np.abs(g) > g_d + 1e-9
        self.g = g[self.rim]
        self.h = np.hypot(x, y)[self.rim] - design.r_m
        self.axis = int(np.flatnonzero(x == 0.0)[0]) if np.any(x == 0.0) else \
            int(np.argmin(np.abs(x)))

    def poses(self, phi):
        return self.kin.pose(self.kin.phi1_of_phi(np.asarray(phi, float)))

    def index(self, use, signs):
        """The k-d tree index of the tooth's rigid segments ``use`` in S1 (cached)."""
        from gearcad.checks.polyline_distance import PolylineIndex

        key = bytes(np.packbits(use)) + bytes(np.asarray(signs, np.int8))
        if getattr(self, "_index_key", None) != key:
            self._index = PolylineIndex(self.line, use=use, signs=signs)
            self._index_key = key
        return self._index

    def place(self, phi: np.ndarray, with_pose: bool = False):
        """Deformed vertices in S2 of the tooth's CS space, (B, n, 2) (and the poses)."""
        phi = np.asarray(phi, float)
        pose = self.poses(phi)
        out = np.moveaxis(pose.place(self.line), 0, 1)             # (B, n, 2)
        if self.rim.any():
            B, k = phi.size, self.g.size
            pv = self.poses((phi[:, None] + self.g[None, :]).ravel())
            h = np.broadcast_to(self.h, (B, k)).ravel()
            px = pv.o2[0] + h * np.sin(pv.psi)
            py = pv.o2[1] + h * np.cos(pv.psi)
            dl = np.broadcast_to(self.design.z1 / self.design.z2 * self.g, (B, k)).ravel()
            c, s = np.cos(dl), np.sin(dl)
            rim = np.stack([px * c + py * s, -px * s + py * c], -1).reshape(B, k, 2)
            out[:, self.rim] = rim
        return (out, pose) if with_pose else out

    def curvature_factor(self) -> float:
        """Bound of how much the rim's curvature grows under the deformation (the sagitta of
        its chords grows by the same factor)."""
        n, w, r = self.design.lobes, self.design.w0, self.design.r_m
        return 1.0 + (n * n - 1) * w / max(r - w, 1e-9)


# ---------------------------------------------------------------------------------------------
# the clearances


def _block_bounds(f: np.ndarray, c: np.ndarray, K: int):
    """Coarse bounds between the blocks of polylines ``f`` (B, n+1, 2) and the shared ``c``:
    per f block and per c block the least lower bound of the distance to the other polyline
    (B, nf), (B, nc), the upper bound of the pose (B,), and the block starts."""
    fs, cs = blocks(f, K), blocks(c, K)
    ef = block_deviation(f, fs)
    ec = block_deviation(c, cs)
    dc = _segment_pairs(f[:, fs[:-1], None], f[:, fs[1:], None], c[None, None, cs[:-1]],
                        c[None, None, cs[1:]])
    slack = ef[:, :, None] + ec[None, None, :]
    low = np.maximum(dc - slack, 0.0)
    return low.min(axis=2), low.min(axis=1), (dc + slack).min(axis=(1, 2)), fs, cs


def _selected(starts: np.ndarray, need: np.ndarray):
    """(row, vertex) pairs of the vertices of the needed blocks ``need`` (B, nb) bool."""
    bi, ji = np.nonzero(need)
    K = int(np.max(np.diff(starts)))
    vtx = starts[ji][:, None] + np.arange(K + 1)[None]
    ok = vtx <= starts[ji + 1][:, None]
    rows = np.broadcast_to(bi[:, None], vtx.shape)[ok]
    return rows, vtx[ok]


def _side_clearance(placed: np.ndarray, axis: int, cs_line: np.ndarray):
    """Signed clearance of the right (vertices 0 .. axis) and left (axis .. end) side of the
    placed FS polylines (B, n, 2) against the CS polyline: (right (B,), left (B,)).

    Per side: the least signed distance of its vertices to the CS, and of the CS vertices in
    the tooth's sector whose nearest FS point lies on that side to the FS. Only the vertices
    of blocks that can hold the least value are measured: blocks whose lower bound lies within
    the pose's upper bound, and blocks lying wholly inside the other part (tested at their
    first vertex); every other block lies wholly outside, farther than that bound."""
    B, n = placed.shape[:2]
    out = []
    g_cs = PS.polar(cs_line)
    g_r = PS.polar(placed[:, 0])
    g_l = PS.polar(placed[:, -1])
    for right, part in ((True, placed[:, :axis + 1]), (False, placed[:, axis:])):
        lf, lc, ub, fs, cs = _block_bounds(part, cs_line, BLOCK)
        # FS blocks: near, or wholly inside the CS (first vertex inside)
        first, _ = signed_distance_blocked(np.ascontiguousarray(part[:, fs[:-1]]), cs_line,
                                           BLOCK)
        need = (lf <= ub[:, None]) | (first < 0)
        rows, vtx = _selected(fs, need)
        best = np.full(B, np.inf)
        if rows.size:
            sd, _ = signed_distance_blocked(part[rows, vtx][:, None], cs_line, BLOCK)
            np.minimum.at(best, rows, sd[:, 0])
        # CS blocks: near, or wholly inside the FS tooth; measured against the whole tooth
        cfirst, _ = signed_distance_blocked(
            np.ascontiguousarray(np.broadcast_to(cs_line[cs[:-1]], (B, len(cs) - 1, 2))),
            placed, BLOCK)
        need = (lc <= ub[:, None]) | (cfirst < 0)
        rows, vtx = _selected(cs, need)
        if rows.size:
            sd, seg = signed_distance_blocked(cs_line[vtx][:, None], placed, BLOCK, rows=rows)
            sd, seg = sd[:, 0], seg[:, 0]
            mine = seg < axis if right else seg >= axis
            g = g_cs[vtx]
            inside = (g >= g_l[rows]) & (g <= g_r[rows]) & mine
            np.minimum.at(best, rows[inside], sd[inside])
        out.append(best)
    return out[0], out[1]


def _block_table(idx: np.ndarray, K: int) -> np.ndarray:
    """The vertex indices ``idx`` cut into blocks of ``K``, (nb, K), padded with -1."""
    nb = -(-len(idx) // K)
    t = np.full(nb * K, -1, np.int64)
    t[:len(idx)] = idx
    return t.reshape(nb, K)


def _disks(pts: np.ndarray, table: np.ndarray):
    """Centre (..., nb, 2) and radius (..., nb) of a disk holding each block's points
    (..., n, 2): the middle of its bounding box and the largest distance from it."""
    v = pts[..., np.maximum(table, 0), :]                      # (..., nb, K, 2)
    ok = (table >= 0)[..., None]
    lo = np.where(ok, v, np.inf).min(axis=-2)
    hi = np.where(ok, v, -np.inf).max(axis=-2)
    c = 0.5 * (lo + hi)
    r = np.where(ok[..., 0], np.hypot(*np.moveaxis(v - c[..., None, :], -1, 0)), 0.0)
    return c, r.max(axis=-1)


def _measure(best, rows, blocks_, table, points_of, signed, extra_rows=None, keep=None):
    """Measure every vertex of the (row, block) pairs exactly and fold the least signed
    distance into ``best`` per row (``keep``: a filter on (row, vertex, signed, segment))."""
    if rows.size == 0:
        return
    vt = table[blocks_]                                           # (P, K)
    ok = vt >= 0
    r = np.broadcast_to(rows[:, None], vt.shape)[ok]
    vx = vt[ok]
    sd, seg = signed(points_of(r, vx), r)
    if keep is not None:
        m = keep(r, vx, sd, seg)
        r, sd = r[m], sd[m]
    np.minimum.at(best, r, sd)


def _side_clearance_fast(fld: "FSField", phi: np.ndarray, cs_line: np.ndarray,
                         cs_index=None, K: int = BLOCK_FAST):
    """The clearances of :func:`_side_clearance` (the same values: every vertex that can hold
    a side's least signed distance is measured exactly), through the indexed search of
    :class:`~gearcad.checks.polyline_distance.PolylineIndex` and a rigorous prefilter by
    blocks of ``K`` vertices: a block inside a disk of radius ``r`` about ``c`` holds no
    signed distance below ``sd(c) - r`` (the signed distance changes by at most the distance
    moved), so only the blocks whose bound lies below the side's best so far (the exact
    values of its most promising block) are measured.

    FS vertices are measured in S2 against the CS (one index); CS vertices in the tooth frame
    S1 of each pose against the FS tooth, whose rigid part is one index and whose rim segments
    (the only ones that move in S1) are measured per pose."""
    from gearcad.checks.polyline_distance import PolylineIndex, corner_signs
    from gearcad.core.geometry2d import s2_to_s1

    placed, pose = fld.place(phi, with_pose=True)                 # (B, n, 2) S2
    B, n = placed.shape[:2]
    axis = fld.axis
    cs_index = cs_index or PolylineIndex(cs_line)
    psi, ox, oy = pose.psi[:, None], pose.o2[0][:, None], pose.o2[1][:, None]

    # ---- FS vertices against the CS (S2), per side
    def fs_signed(pts, rows):
        return cs_index.signed(pts)

    bests = []
    for idx in (np.arange(0, axis + 1), np.arange(axis, n)):
        table = _block_table(idx, K)
        c, r = _disks(placed, table)                              # (B, nb, 2), (B, nb)
        sc, _ = cs_index.signed(c.reshape(-1, 2))
        lb = sc.reshape(B, -1) - r
        best = np.full(B, np.inf)
        first = np.argmin(lb, axis=1)
        pts_of = lambda rr, vx: placed[rr, vx]                   # noqa: E731
        _measure(best, np.arange(B), first, table, pts_of, fs_signed)
        more = lb < best[:, None]
        more[np.arange(B), first] = False
        bi, ji = np.nonzero(more)
        _measure(best, bi, ji, table, pts_of, fs_signed)
        bests.append(best)

    # ---- CS vertices of the tooth's sector against the FS tooth (S1 of each pose)
    line1 = np.broadcast_to(fld.line, (B, n, 2)).copy()
    if fld.rim.any():
        x1, y1 = s2_to_s1(placed[:, fld.rim, 0], placed[:, fld.rim, 1], psi, ox, oy)
        line1[:, fld.rim] = np.stack([x1, y1], -1)
    sg_b = corner_signs(line1)                                    # (B, n)
    sg0 = corner_signs(fld.line)
    moving = fld.rim | (sg_b != sg0[None]).any(axis=0)
    use = ~(moving[:-1] | moving[1:])
    fs_index = fld.index(use, sg0)
    er = np.flatnonzero(~use)
    ea = line1[:, er]
    ed = line1[:, er + 1] - ea
    ess, ese = sg_b[:, er], sg_b[:, er + 1]
    eseg = np.broadcast_to(er, (B, er.size))

    def cs_signed(pts, rows):
        if er.size == 0:
            return fs_index.signed(pts)
        return fs_index.signed(pts, extra=(ea[rows], ed[rows], ess[rows], ese[rows],
                                           eseg[rows]))

    def to_s1(rows, pts2):
        x1, y1 = s2_to_s1(pts2[..., 0], pts2[..., 1], pose.psi[rows], pose.o2[0][rows],
                          pose.o2[1][rows])
        return np.stack([x1, y1], -1)

    g_cs = PS.polar(cs_line)
    g_r = PS.polar(placed[:, 0])
    g_l = PS.polar(placed[:, -1])
    ctab = _block_table(np.arange(len(cs_line)), K)
    cc, cr = _disks(cs_line, ctab)                                # (nb, 2), (nb,)
    gv = g_cs[np.maximum(ctab, 0)]
    okv = ctab >= 0
    gmin = np.where(okv, gv, np.inf).min(axis=1)
    gmax = np.where(okv, gv, -np.inf).max(axis=1)
    sector = (gmax[None] >= g_l[:, None]) & (gmin[None] <= g_r[:, None])   # (B, nbc)
    bi, ji = np.nonzero(sector)
    lb = np.full(sector.shape, np.inf)
    if bi.size:
        sc, _ = cs_signed(to_s1(bi, cc[ji]), bi)
        lb[bi, ji] = sc - cr[ji]
    ub = np.maximum(bests[0], bests[1])
    bi, ji = np.nonzero(lb < ub[:, None])
    right, left = bests
    if bi.size:
        vt = ctab[ji]
        ok = vt >= 0
        rr = np.broadcast_to(bi[:, None], vt.shape)[ok]
        vx = vt[ok]
        g = g_cs[vx]
        inside = (g >= g_l[rr]) & (g <= g_r[rr])
        rr, vx = rr[inside], vx[inside]
        if rr.size:
            sd, seg = cs_signed(to_s1(rr, cs_line[vx]), rr)
            mine = seg < axis
            np.minimum.at(right, rr[mine], sd[mine])
            np.minimum.at(left, rr[~mine], sd[~mine])
    return right, left


#: threads of the compiled clearance (the kernel releases the GIL)
THREADS = 2


def _side_clearance_compiled(fld: "FSField", phi: np.ndarray, cs_line: np.ndarray, ns,
                             K: int = BLOCK):
    """The clearances of :func:`_side_clearance` through the compiled kernel
    (:func:`gearcad.core.kernels._parts_clearance`): every FS vertex and every CS vertex of
    the tooth's sector measured exactly, each against the blocks of the other polyline that
    can hold its nearest segment; the poses split between ``THREADS`` threads."""
    from concurrent.futures import ThreadPoolExecutor

    from gearcad.checks.polyline_distance import corner_signs

    placed = np.ascontiguousarray(fld.place(phi))                   # (B, n, 2) S2
    cs_line = np.ascontiguousarray(cs_line, dtype=float)
    B = placed.shape[0]
    g_cs = PS.polar(cs_line)
    g_r = np.ascontiguousarray(PS.polar(placed[:, 0]))
    g_l = np.ascontiguousarray(PS.polar(placed[:, -1]))
    sign = np.ascontiguousarray(corner_signs(cs_line))
    right, left = np.empty(B), np.empty(B)
    cuts = np.linspace(0, B, THREADS + 1).astype(int)

    def part(k):
        ns._parts_clearance(placed, fld.axis, cs_line, sign, g_cs, g_r, g_l, K,
                            cuts[k], cuts[k + 1], right, left)

    if THREADS > 1 and B > 1:
        with ThreadPoolExecutor(THREADS) as pool:
            list(pool.map(part, range(THREADS)))
    else:
        for k in range(THREADS):
            part(k)
    return right, left


def check_sections(design, profile, sec: PartSections, factors, angles: int = ANGLES,
                   teeth=None, method: str = "fast") -> tuple:
    """Clearances of every section: (right, left) arrays (sections, teeth, angles), the
    teeth, WG angles and reduced positions. ``method``: "fast" (the compiled kernel,
    :func:`_side_clearance_compiled`, where numba is installed, else the indexed search),
    "indexed" (the indexed search, :func:`_side_clearance_fast`) or "reference" (the block
    filter over every vertex, :func:`_side_clearance`); all give the same values."""
    if method not in ("fast", "indexed", "reference"):
        raise ValueError(f"method {method!r}: must be fast, indexed or reference")
    d = design
    teeth = np.arange(d.z1) if teeth is None else np.asarray(teeth)
    theta = wg_angles(d, angles)
    period = 2 * math.pi / d.lobes
    red = lambda p: (p + period / 2) % period - period / 2  # noqa: E731
    phi = red(2 * math.pi * teeth[:, None] / d.z1 + d.z2 / d.z1 * theta[None, :])
    classes = np.arange(tooth_period(d))
    cls_phi = red(2 * math.pi * classes[:, None] / d.z1 + d.z2 / d.z1 * theta[None, :])
    inv = teeth % tooth_period(d)
    R = np.empty((len(sec.z), len(teeth), len(theta)))
    L = np.empty_like(R)
    flat = cls_phi.ravel()
    ns = None
    if method == "fast":
        from gearcad.core import kernels

        ns = kernels.compiled()
    for s, z in enumerate(sec.z):
        fld = FSField(d, profile, float(factors[s]), sec.fs[s])
        if method == "reference":
            r, l_ = _side_clearance(fld.place(flat), fld.axis, sec.cs[s])
        elif ns is not None:
            r, l_ = _side_clearance_compiled(fld, flat, sec.cs[s], ns)
        else:
            r, l_ = _side_clearance_fast(fld, flat, sec.cs[s])
        R[s] = r.reshape(cls_phi.shape)[inv]
        L[s] = l_.reshape(cls_phi.shape)[inv]
    return R, L, teeth, theta, phi


def section_factors(design, sec: PartSections, coning: bool = True, factors=None,
                    cup_length: float | None = None) -> tuple[float, ...]:
    """The w0 factor at each section: 1 without coning; else the (front, middle, rear)
    factors (default: the linear cup model of :func:`gearcad.checks.coning.coning_factors`
    with the face width of the parts) interpolated linearly along the face width."""
    if not coning:
        return tuple(1.0 for _ in sec.z)
    f = tuple(factors) if factors is not None else \
        coning_factors(design, cup_length=cup_length, face_width=sec.face_width)
    u = np.asarray(sec.z) / sec.face_width
    return tuple(float(x) for x in np.interp(u, [0.0, 0.5, 1.0], f))


def section_names(n: int) -> tuple[str, ...]:
    if n == 1:
        return ("middle",)
    if n == 3:
        return ("front", "middle", "rear")
    names = [f"z{k}" for k in range(n)]
    names[0], names[-1] = "front", "rear"
    if n % 2:
        names[n // 2] = "middle"
    return tuple(names)


def check_parts(analysis, fs_part, cs_part, levels: int = LEVELS, angles: int = ANGLES,
                coning: bool = True, factors=None, cup_length: float | None = None,
                deflection: float = PS.DEFLECTION, teeth=None, sources=None) -> PartsCheck:
    """The mesh check of the parts as built (module docstring).

    ``fs_part``, ``cs_part``: build123d parts or OCP shapes (the solids of
    :func:`gearcad.solids.parts.build_parts`, or :func:`gearcad.checks.parts_input.read_part`).
    ``levels`` axial sections evenly spaced from the front (open end) to the rear of the
    common face width; ``coning`` False takes the nominal ``w0`` in every section; ``factors``
    (front, middle, rear) replace the linear cup model."""
    t0 = time.perf_counter()
    d, prof = analysis.design, analysis.profile
    bands = part_bands(analysis)
    sec = part_sections(d, fs_part, cs_part, bands["flexspline"], bands["circular_spline"],
                        levels, deflection)
    t1 = time.perf_counter()
    f = section_factors(d, sec, coning, factors, cup_length)
    R, L, teeth, theta, phi = check_sections(d, prof, sec, f, angles, teeth)
    t2 = time.perf_counter()
    grow = FSField(d, prof, max(f), sec.fs[0]).curvature_factor()
    band = sec.fs_deflection * grow + sec.cs_deflection
    names = section_names(len(sec.z)) if not np.ndim(levels) else \
        tuple(f"z{z:.3g}" for z in sec.z)
    return PartsCheck(sections=names, z=sec.z, factors=f,
                      coning=bool(coning), teeth=teeth, theta=theta, phi=phi, right=R, left=L,
                      band=float(band),
                      deflection={"flexspline": sec.fs_deflection,
                                  "circular_spline": sec.cs_deflection},
                      sources=dict(sources or {"flexspline": "built",
                                               "circular_spline": "built"}),
                      time_s=time.perf_counter() - t0,
                      timings={"tessellation_s": t1 - t0, "clearance_s": t2 - t1})


def _shape(part):
    return getattr(part, "wrapped", part)
