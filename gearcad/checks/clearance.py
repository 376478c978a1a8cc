"""Exact 2D meshing clearance between the placed FS tooth and the CS (docs/theory.md section 6).

numpy/scipy only. Everything is in mm and rad.

Definitions
-----------
- The **right side** of the FS tooth is the open chain, in S1: half tip line ``(0, y_tip) -> A``,
  convex arc AB, tangent BC, concave arc CE and the **rim arc** E -> M. Between two teeth the
  FS root is the rim: the deformed neutral curve offset outward by ``ds`` along its normal
  (:class:`RimArcs`). In the tooth frame it passes through ``(0, ds)`` with a horizontal
  tangent and falls below the line ``y1 = ds`` by about ``x1^2 / (2 R)``; the engine models it,
  per pose, as the circle through ``(0, ds)``, tangent there, and through the exact rim point M
  midway (by neutral arc length) to the next tooth, where the next tooth's left side ends too.
  (The neglected cubic term is below ``4/27 |kappa'| x_M^3``, tens of nanometres at most in the
  design domain.) At zero deformation it is the root circle of radius ``r_m + ds``. Root point D
  of the tooth (on ``y1 = ds``) lies above the rim curve, so **the concave arc is continued
  beyond D until it meets the rim** at E; the flank meets the rim with a corner there (a
  fillet-free root, as the solids model it). The left side is its mirror image. The
  kinematics and the CS are symmetric about ``x2 = 0``, so the left side at ``phi`` is the
  mirror image of the right side at ``-phi``: ``c_left(phi) = c_right(-phi)``.
- The **CS** near tooth space 0 is the chain, in S2: tip arc of space -1, left flank of space 0
  (tip -> root), root arc of space 0, right flank (root -> tip), tip arc, left flank of space 1
  and its root arc (material on the left of the direction of travel).
- **Signed distance to the CS** (:class:`RegionSDF`): the unsigned distance is the minimum of
  the closed-form distances to the chain's arcs and lines; its sign is that of the nearest
  piece: the side of the piece when the foot of the perpendicular lies inside it, the convexity
  of the corner when the nearest point is a corner (a point whose nearest point is a convex
  corner of the material is outside it, a reflex corner inside). Positive in the tooth space,
  negative inside the CS material.
- **Signed clearance of one side** (:func:`side_clearance`): the minimum, over closed-form
  candidate points, of the signed distance. Candidates are the end points of the FS pieces,
  the critical points of each FS piece with respect to each CS circle or line (on an FS arc the
  two points on the line of centres, or at the CS line's normal; on an FS line the foot of the
  perpendicular from a CS arc's centre), and the CS corners that lie within the side's span
  ``0 <= x1 <= x_M`` measured to the FS side (inside when under the tip line and inside the
  flank, or under the rim arc). Corners beyond the span belong to the neighbouring tooth's
  side, which the sweep evaluates at its own position. Where the side is clear this is exactly the minimum distance
  between the two outlines (every pair of pieces attains its minimum at one of these
  configurations). Where it interferes it is minus the depth of the deepest such point of one
  outline inside the other: exact for the penetration of one arc into a conforming arc, an end
  point or a corner, which is how micrometre interference looks on these teeth.
- **Circumferential backlash** of a side: the rigid rotation of the placed tooth about the gear
  centre that closes its gap (clockwise for the right side, counter-clockwise for the left),
  times the FS pitch radius ``r_p1``; negative where the side interferes (the rotation that
  separates it). NaN where no rotation up to half a CS pitch brings the side into contact.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass, replace

import numpy as np

from gearcad.core import kernels
from gearcad.core.geometry2d import (Arc, Line, arc_distance, cross, rotate_chain, s1_to_s2,
                                     s2_to_s1, segment_distance)
from gearcad.core.conjugate import refine_brackets
from gearcad.core.kinematics import ExactKinematics, Pose
from gearcad.core.rim import RimArcs, inside_side, rim_arcs

G1_TURN = 1e-9   # rad: corners turning less than this are treated as smooth

#: whether the engines share their pose-only work (:func:`plain_path` turns it off)
_SHARING = {"on": True}
#: the sweeps made (:func:`sweep`), by engine, tooth and positions: the coning sections, the
#: axial table and the nominal sweep ask for the same section more than once
_SWEEPS: "OrderedDict[tuple, tuple]" = OrderedDict()
_SWEEPS_KEPT = 16


def sharing() -> bool:
    """Whether the engines share their pose-only work (the default): each pose of a set of
    positions is solved once (positions equal to the bit are one pose), the rim of a tooth's
    poses is made once for the whole backlash search, and a sweep already made of the same
    tooth, kinematics, CS and angles is taken again. Every number is the one the plain path
    gives (:func:`plain_path`): the pose, rim and clearance of a position depend on that
    position alone."""
    return _SHARING["on"]


@contextmanager
def plain_path():
    """Within the block every engine computes each stage's poses on its own, as they come
    (no shared poses, no sweeps taken again): the reference the shared path is checked
    against."""
    old = _SHARING["on"]
    _SHARING["on"] = False
    try:
        yield
    finally:
        _SHARING["on"] = old


#: every other cache of shared work (:func:`shared_cache`), emptied with the sweeps
_CACHES: list = []


def shared_cache() -> "OrderedDict":
    """A new cache of shared work (least recently used first) that :func:`clear_shared`
    empties."""
    c: OrderedDict = OrderedDict()
    _CACHES.append(c)
    return c


def clear_shared() -> None:
    """Forget the sweeps and everything else kept for sharing."""
    _SWEEPS.clear()
    for c in _CACHES:
        c.clear()


def _bits(x: np.ndarray) -> np.ndarray:
    """The float64 positions as their bit patterns (equal bits: the same position)."""
    return np.ascontiguousarray(x, dtype=float).view(np.int64)


# ---------------------------------------------------------------------------------------------
# signed distance to a region bounded by a chain of arcs and lines


class RegionSDF:
    """Signed distance (positive on the right of the chain, i.e. outside the material, which
    lies on the left of the direction of travel) to an open chain of exact primitives."""

    def __init__(self, chain: list):
        self.chain = list(chain)
        n = len(self.chain)
        turn = np.zeros(n + 1)
        for j in range(1, n):
            ta = self.chain[j - 1].tangent_at_end()
            tb = self.chain[j].tangent_at_start()
            turn[j] = float(cross(ta[0], ta[1], tb[0], tb[1]))
        # vertex sign: +1 convex corner of the material (left turn), -1 reflex, 0 smooth/open
        self.vertex_sign = np.where(turn > G1_TURN, 1.0, np.where(turn < -G1_TURN, -1.0, 0.0))
        self.vertices = np.array([p.start for p in self.chain] + [self.chain[-1].end])

    def __call__(self, pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, dtype=float)
        ker = kernels.compiled()
        if ker is not None:
            if not hasattr(self, "_table"):
                self._table = kernels.chain_table(self.chain)
            flat = pts.reshape(-1, 2)
            out = np.empty(flat.shape[0])
            ker._region_sdf(np.ascontiguousarray(flat[:, 0]), np.ascontiguousarray(flat[:, 1]),
                            self._table, np.ascontiguousarray(self.vertices, dtype=float),
                            self.vertex_sign, out)
            return out.reshape(pts.shape[:-1])
        px, py = pts[..., 0], pts[..., 1]
        dv = [np.sqrt((px - vx) ** 2 + (py - vy) ** 2) for vx, vy in self.vertices]
        best = np.full(px.shape, np.inf)
        signed = np.zeros(px.shape)
        for j, prim in enumerate(self.chain):
            sx, sy = prim.start
            ex, ey = prim.end
            if isinstance(prim, Arc):
                cx, cy = prim.center
                sg = 1.0 if prim.sweep >= 0 else -1.0
                rx, ry = px - cx, py - cy
                r = np.sqrt(rx * rx + ry * ry)
                on = ((sg * cross(sx - cx, sy - cy, rx, ry) >= 0)
                      & (sg * cross(rx, ry, ex - cx, ey - cy) >= 0))
                ext = sg * (r - prim.radius)
            else:
                dx, dy = ex - sx, ey - sy
                L2 = dx * dx + dy * dy
                u = ((px - sx) * dx + (py - sy) * dy) / L2
                on = (u >= 0) & (u <= 1)
                ext = -cross(dx, dy, px - sx, py - sy) / math.sqrt(L2)
            ds, de = dv[j], dv[j + 1]
            use_s = ds <= de
            d = np.where(on, np.abs(ext), np.where(use_s, ds, de))
            closer = d < best
            if not closer.any():
                continue
            vs = np.where(use_s, self.vertex_sign[j], self.vertex_sign[j + 1])
            sgn = np.where(on | (vs == 0), np.sign(ext), vs)
            best = np.where(closer, d, best)
            signed = np.where(closer, sgn * d, signed)
        return signed


# ---------------------------------------------------------------------------------------------
# the two sides


def fs_right_side(profile, rim=None) -> list:
    """Right side of the FS tooth in S1 (see the module docstring).

    ``rim``: the rim of one pose (a :class:`~gearcad.core.rim.RimArcs` of scalars, e.g.
    ``engine.rim_at(phi)``): the concave arc runs on to the joint E and the rim arc to M.
    Without it the side ends with the straight line ``D -> (pi m / 2, ds)`` of the tooth frame
    (no deformation information; not what the checks use)."""
    th = profile.tooth
    conv, bc, conc = profile.flank_chain()
    if rim is None:
        x_half = math.pi * profile.module / 2
        return [Line((0.0, profile.y_tip), profile.A), conv, bc, conc,
                Line(profile.D, (x_half, th.ds))]
    e = (float(rim.joint[0]), float(rim.joint[1]))
    m = (float(rim.end[0]), float(rim.end[1]))
    return [Line((0.0, profile.y_tip), profile.A), conv, bc, Arc(profile.Of, th.rho_f, profile.C, e),
            Arc((0.0, float(rim.center_y)), float(rim.radius), e, m)]


def cs_window(cs) -> list:
    """The CS outline around tooth space 0, S2, material on the left (module docstring)."""
    pitch = cs.tooth_space_angle
    sp0 = cs.space_chain()                       # left0 (3), root0, right0 (3), tip0
    n_flank = len(cs.flank_chain())
    tip_m1 = rotate_chain(sp0, -pitch)[-1]
    sp1 = rotate_chain(sp0, pitch)
    return [tip_m1, *sp0, *sp1[:n_flank + 1]]


@dataclass(frozen=True)
class _FSPieces:
    """FS side pieces of a batch of poses as arrays in S1 for the candidate construction:
    arcs ``(cx, cy, radius, start_dir (M, 2), end_dir (M, 2), sweep_sign)`` (scalars or (M,)),
    lines ``(start, end)`` and end points ``(M, 2)``."""

    arcs: list
    lines: list
    ends: list


def _arc_dir(cx, cy, p):
    return np.stack([p[..., 0] - cx, p[..., 1] - cy], axis=-1)


def _fs_pieces(profile, rim: RimArcs) -> _FSPieces:
    """The right side at every pose of ``rim``: half tip line, convex arc, BC (fixed), concave
    arc C -> E and rim arc E -> M (per pose)."""
    th = profile.tooth
    M = rim.radius.size
    ones = np.ones((M, 1))
    A, B, C = (np.asarray(q) * ones for q in (profile.A, profile.B, profile.C))
    ox, oy = profile.Of
    ax, ay = profile.Oa
    E, Mp = rim.joint, rim.end
    arcs = [(ax, ay, th.rho_a, _arc_dir(ax, ay, A), _arc_dir(ax, ay, B), -1.0),
            (ox, oy, th.rho_f, _arc_dir(ox, oy, C), _arc_dir(ox, oy, E), 1.0),
            (0.0, rim.center_y, rim.radius, _arc_dir(0.0, rim.center_y, E),
             _arc_dir(0.0, rim.center_y, Mp), -1.0)]
    lines = [(np.array([0.0, profile.y_tip]), np.asarray(profile.A)),
             (np.asarray(profile.B), np.asarray(profile.C))]
    tip0 = np.array([0.0, profile.y_tip]) * ones
    return _FSPieces(arcs=arcs, lines=lines, ends=[tip0, A, B, C, E, Mp])


class ClearanceEngine:
    """Signed clearance of the FS tooth sides against a CS flank, vectorised over poses.

    ``kin`` must be the exact kinematics (the real motion); ``cs`` is the :class:`CSFlank` of
    either principle. The side outline at a pose, rim included, is :meth:`side_at` (the 3D
    check meshes the same outline).
    """

    def __init__(self, profile, cs, kin: ExactKinematics, table_cells: int = 2049):
        self.profile = profile
        self.cs = cs
        self.kin = kin
        self.design = kin.design
        self.window = cs_window(cs)
        self.sdf = RegionSDF(self.window)
        self.cs_circles = [(np.asarray(p.center), p.radius) for p in self.window
                           if isinstance(p, Arc)]
        self.cs_lines = [(np.asarray(p.start), np.asarray(p.end)) for p in self.window
                         if isinstance(p, Line)]
        # CS corners (joints that are not smooth), measured against the FS side
        corner = self.sdf.vertex_sign != 0
        self.cs_corners = self.sdf.vertices[corner]
        lo, hi = kin.lobe
        margin = 0.05 + 2 * math.pi / self.design.z1
        self._g = np.linspace(lo - margin, hi + margin, table_cells)
        self._F = kin.F_sorted(self._g)

    # ---------------------------------------------------------------------------------------
    def shared_key(self) -> tuple:
        """What the engine's sweeps depend on besides its tooth and CS: the engine's kind (its
        side pieces), the kinematics (model, tooth counts) and the table of F."""
        kin = self.kin
        return (type(self), type(kin), repr(getattr(kin, "model", None)), kin.z1, kin.z2,
                repr(float(kin.r_m)), _bits(self._g).tobytes())

    @property
    def lobe_period(self) -> float:
        return 2 * math.pi / self.design.lobes

    def reduce(self, phi) -> np.ndarray:
        """Undeformed positions reduced to the lobe around the major axis, [-pi/n, pi/n)."""
        p = self.lobe_period
        return (np.asarray(phi, dtype=float) + p / 2) % p - p / 2

    def _phi1(self, phi, settled: float | None = None):
        """``phi1`` of undeformed positions near the lobe (table start, Newton to rounding:
        three steps, or with ``settled`` (rad) fewer where every step so far moved less)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        g = np.interp(phi, self._F, self._g)
        kin = self.kin
        for _ in range(3):
            k = np.clip(np.searchsorted(self._g, g), 1, len(self._g) - 1)
            k = np.where(np.abs(self._g[k - 1] - g) < np.abs(self._g[k] - g), k - 1, k)
            anchor = (self._g[k], self._F[k])
            step = (kin.F(g, anchor) - phi) / kin.dF(g)
            g = g - step
            if settled is not None and not (np.abs(step) >= settled).any():
                break
        k = np.clip(np.searchsorted(self._g, g), 1, len(self._g) - 1)
        return g, (self._g[k], self._F[k])

    def poses(self, phi, settled: float | None = None) -> Pose:
        """Exact poses at undeformed positions ``phi`` (inside one lobe): table start, then
        Newton on the anchored Gauss-Legendre F (to rounding). ``settled`` (rad): stop the
        Newton steps once a step moves every position less than this; a step leaves an error of
        about ``|F''| / (2 F')`` (below ``lobes^2 w0 / r_m``) times its own square, so after a
        step below ``1e-8`` rad the positions are at rounding."""
        g, anchor = self._phi1(phi, settled)
        return self.kin.pose(g, anchor=anchor)

    def rim(self, phi) -> RimArcs:
        """The rim of the right side at undeformed positions ``phi`` (:mod:`gearcad.core.rim`):
        circle, flank-rim joint E and end M, per position."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        return rim_arcs(_TableKinematics(self), self.profile, phi, ahead=True)

    def rim_at(self, phi: float) -> RimArcs:
        """The rim of one position, as scalars (for :func:`fs_right_side`)."""
        r = self.rim(np.array([float(phi)]))
        return RimArcs(float(r.radius[0]), float(r.center_y[0]), r.joint[0], r.end[0],
                       float(r.t_joint[0]))

    def side_at(self, phi: float) -> list:
        """The right side of the tooth at undeformed position ``phi`` as exact primitives in S1
        (half tip line, flank, concave arc to the rim, rim arc to M). The left side at ``phi``
        is the mirror image of ``side_at(-phi)``."""
        return fs_right_side(self.profile, self.rim_at(self.reduce(phi)))

    # ---------------------------------------------------------------------------------------
    def pose_frame(self, pose: Pose) -> "PoseFrame":
        """What the clearance of a pose needs of the CS, whatever the FS tooth
        (:class:`PoseFrame`)."""
        ox, oy = pose.o2
        # the distinct centres (the tip and root circles share the gear centre: a centre met
        # twice gives the same candidates twice)
        uniq = np.unique(np.array([cc for cc, _ in self.cs_circles], dtype=float).reshape(-1, 2),
                         axis=0)
        centres = [s2_to_s1(cc[0], cc[1], pose.psi, ox, oy) for cc in uniq]
        normals = []
        for a, b in self.cs_lines:
            t = (b - a) / np.hypot(*(b - a))
            normals.append(s2_to_s1(-t[1], t[0], pose.psi, 0.0, 0.0))
        M = pose.psi.size
        return PoseFrame(np.array(centres, dtype=float).reshape(len(centres), 2, M),
                         np.array(normals, dtype=float).reshape(len(normals), 2, M),
                         pose.to_tooth(self.cs_corners), np.cos(pose.psi), np.sin(pose.psi))

    def side_pieces(self, profile, rim: RimArcs) -> _FSPieces:
        """The FS right side of ``profile`` with the rim ``rim``, as the engine's pieces."""
        return _fs_pieces(profile, rim)

    def side_clearance(self, p: Pose, rim: RimArcs, profile=None,
                       frame: "PoseFrame | None" = None) -> np.ndarray:
        """Signed clearance (mm) of the right side of ``profile`` (default the engine's) at
        the poses ``p`` with their rim arcs ``rim``; ``frame``: :meth:`pose_frame` of ``p``
        where the caller has it."""
        prof = self.profile if profile is None else profile
        fr = self.pose_frame(p) if frame is None else frame
        fs = self.side_pieces(prof, rim)
        kernel = _candidate_kernel() if sharing() else None
        if kernel is not None:
            idx, x2, y2 = _compiled_candidates(kernel, p, fs, fr)
        else:
            idx, q1 = self._candidates(p, fs, fr)
            # S1 -> S2 (gearcad.core.geometry2d.s1_to_s2, with each pose's cos and sin once)
            c, s_ = fr.cos[idx], fr.sin[idx]
            x2 = q1[:, 0] * c + q1[:, 1] * s_ + p.o2[0][idx]
            y2 = -q1[:, 0] * s_ + q1[:, 1] * c + p.o2[1][idx]
        best = np.full(p.psi.size, np.inf)
        np.minimum.at(best, idx, self.sdf(np.stack([x2, y2], axis=-1)))
        # CS corners against the FS side (S1)
        dq = self._corner_clearance(fr.corners, fs, rim, prof).min(axis=0)
        return np.minimum(best, dq)

    def _candidates(self, pose: Pose, fs: _FSPieces, frame: "PoseFrame"
                    ) -> tuple[np.ndarray, np.ndarray]:
        """The valid FS candidate points of every pose: pose index (K,) and S1 point (K, 2)."""
        M = pose.psi.size
        every = np.arange(M)
        idx, pts = [], []
        for e in fs.ends:
            idx.append(every)
            pts.append(e)
        cx, cy = frame.centres[:, 0], frame.centres[:, 1]              # (C, M)
        nx, ny = frame.normals[:, 0], frame.normals[:, 1]              # (L, M)
        for (cx0, cy0, ra, sd, ed, sg) in fs.arcs:
            # every direction at once: towards each centre and each line normal, and the
            # opposite ones (both cross products change sign exactly)
            vx, vy = cx - cx0, cy - cy0
            n = np.sqrt(vx * vx + vy * vy)
            dx = np.concatenate([vx / n, nx])
            dy = np.concatenate([vy / n, ny])
            ts = sg * cross(sd[:, 0], sd[:, 1], dx, dy)
            te = sg * cross(dx, dy, ed[:, 0], ed[:, 1])
            for sign, valid in ((1.0, (ts >= 0) & (te >= 0)), (-1.0, (ts <= 0) & (te <= 0))):
                r, k = np.nonzero(valid)
                rr = ra[k] if np.ndim(ra) else ra
                xc = cx0[k] if np.ndim(cx0) else cx0
                yc = cy0[k] if np.ndim(cy0) else cy0
                idx.append(k)
                pts.append(np.column_stack([xc + rr * (sign * dx[r, k]),
                                            yc + rr * (sign * dy[r, k])]))
        for (a, b) in fs.lines:
            d = b - a
            L2 = float(d @ d)
            u = ((cx - a[0]) * d[0] + (cy - a[1]) * d[1]) / L2
            r, k = np.nonzero((u > 0) & (u < 1))
            idx.append(k)
            pts.append(a + u[r, k][:, None] * d)
        return np.concatenate(idx), np.concatenate(pts)

    def _corner_clearance(self, q: np.ndarray, fs: _FSPieces, rim: RimArcs,
                          profile) -> np.ndarray:
        """Signed distance of CS corners to the FS right side, q (V, M, 2) in S1, for corners
        within the side's span ``0 <= x1 <= x_M`` (negative inside the material); corners
        beyond it belong to the neighbouring side (infinite here)."""
        V, M = q.shape[:2]
        kernel = _corner_kernel() if sharing() else None
        if kernel is not None:
            return _compiled_corners(kernel, q, fs, rim, profile)
        qf = q.reshape(-1, 2)
        pose_i = np.tile(np.arange(M), V)
        span = np.flatnonzero((qf[:, 0] >= 0) & (qf[:, 0] <= rim.end[pose_i, 0]))
        x, y, pose_i = qf[span, 0], qf[span, 1], pose_i[span]
        dist = np.min([segment_distance(x, y, a, b) for a, b in fs.lines], axis=0)
        for (cx, cy, r, sd, ed, sg) in fs.arcs:
            take = (lambda v: v[pose_i] if np.ndim(v) else v)  # noqa: E731
            dist = np.minimum(dist, arc_distance(x, y, take(cx), take(cy), take(r),
                                                 sd[pose_i], ed[pose_i], sg))
        inside = inside_side(profile, x, y, rim.joint[pose_i, 1], rim.center_y[pose_i],
                             rim.radius[pose_i])
        out = np.full(V * M, np.inf)
        out[span] = np.where(inside, -dist, dist)
        return out.reshape(V, M)

    def right_clearance(self, pose: Pose, chunk: int = 8192) -> np.ndarray:
        """Signed clearance (mm) of the FS right side at each pose (module docstring)."""
        M = pose.psi.size
        out = np.empty(M)
        for lo in range(0, M, chunk):
            sl = slice(lo, min(M, lo + chunk))
            p = _take_pose(pose, sl)
            out[sl] = self.side_clearance(p, self.rim(p.phi))
        return out

    def _right_with_rim(self, pose: Pose, rim: RimArcs, chunk: int = 8192) -> np.ndarray:
        """:meth:`right_clearance` of poses whose rim is known already (``rim`` of
        ``pose.phi``: the rim of a position does not change when the tooth turns about the
        gear centre)."""
        M = pose.psi.size
        out = np.empty(M)
        for lo in range(0, M, chunk):
            sl = slice(lo, min(M, lo + chunk))
            out[sl] = self.side_clearance(_take_pose(pose, sl), rim.take(sl))
        return out

    def _shared_poses(self, phi: np.ndarray) -> tuple[Pose, RimArcs]:
        """The poses at ``phi`` (distinct positions, sorted by :func:`_bits`) and their rim.
        The rim asks for the poses at the positions the poses give back (``pose.phi``, the
        undeformed position of the solved ``phi1``): where that is ``phi`` to the bit it is
        the pose already had, and only the others are solved."""
        pose = self.poses(phi)
        known, asked = _bits(phi), _bits(pose.phi)
        j = np.minimum(np.searchsorted(known, asked), known.size - 1)
        same = known[j] == asked
        p0 = _take_pose(pose, j)
        if not same.all():
            p0 = _fill_pose(p0, ~same, self.poses(pose.phi[~same]))
        rim = rim_arcs(_TableKinematics(self), self.profile, pose.phi, ahead=True, pose0=p0)
        return pose, rim

    def clearance(self, phi, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """(right, left) signed clearance at undeformed positions ``phi`` (any shape). Each
        distinct position is evaluated once (:func:`sharing`)."""
        phi = np.asarray(phi, dtype=float)
        red = self.reduce(phi).ravel()
        both = np.concatenate([red, self.reduce(-red)])
        if sharing():
            ub, inv = np.unique(_bits(both), return_inverse=True)
            pose, rim = self._shared_poses(ub.view(float))
            c = self._right_with_rim(pose, rim, chunk)[inv.ravel()]
        else:
            c = self.right_clearance(self.poses(both), chunk)
        n = red.size
        return c[:n].reshape(phi.shape), c[n:].reshape(phi.shape)

    # ---------------------------------------------------------------------------------------
    def rotated_right(self, pose: Pose, delta) -> Pose:
        """The pose rotated rigidly about the gear centre by ``delta`` (clockwise, rad)."""
        gamma = pose.gamma + delta
        o2 = np.stack([pose.rho * np.sin(gamma), pose.rho * np.cos(gamma)])
        return replace(pose, gamma=gamma, psi=pose.psi + delta, o2=o2)

    def backlash(self, phi, iterations: int = 60) -> dict:
        """Backlash of teeth at undeformed positions ``phi`` (docs/theory.md section 6).

        Returns normal clearance and circumferential backlash (mm) of both sides."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        red = self.reduce(phi)
        both = np.concatenate([red, self.reduce(-red)])
        if sharing():
            # each distinct position once, its rim once for the whole search
            ub, inv = np.unique(_bits(both), return_inverse=True)
            pose, rim = self._shared_poses(ub.view(float))
            c0 = self._right_with_rim(pose, rim)
            inv = inv.ravel()
            delta = self._closing_rotation(pose, c0, iterations, rim=rim)[inv]
            c0 = c0[inv]
        else:
            pose = self.poses(both)
            c0 = self.right_clearance(pose)
            delta = self._closing_rotation(pose, c0, iterations)
        n = red.size
        rp1 = self.design.r_p1
        return {"phi": phi, "clearance_right": c0[:n], "clearance_left": c0[n:],
                "backlash_right": delta[:n] * rp1, "backlash_left": delta[n:] * rp1,
                "rotation_right": delta[:n], "rotation_left": delta[n:]}

    def _closing_rotation(self, pose: Pose, c0: np.ndarray, iterations: int,
                          scan: int = 24, rim: RimArcs | None = None) -> np.ndarray:
        """The smallest rotation that closes the gap (``c(delta) = 0``): a coarse scan for the
        first sign change (towards the CS flank for a gap, away from it for an interference),
        then the vectorised bracket refinement of the conjugate solve on that bracket.
        ``rim``: the rim of ``pose.phi`` where the caller has it (the turned tooth keeps it)."""
        if rim is None:
            def right(p, i=None):
                return self.right_clearance(p)
        else:
            def right(p, i=None):
                return self._right_with_rim(p, rim if i is None else rim.take(i))
        half = 0.5 * self.cs.tooth_space_angle
        gap = c0 >= 0
        # a gap closes within half a pitch; an interference of depth e opens within a few e/r
        reach = np.where(gap, half, np.minimum(half, 20 * np.abs(c0) / self.design.r_p1 + 1e-9))
        sgn = np.where(gap, 1.0, -1.0)
        a, fa = np.zeros_like(c0), c0.copy()
        b, fb = np.full_like(c0, np.nan), np.full_like(c0, np.nan)
        found = np.zeros(c0.shape, bool)
        for k in range(1, scan + 1):
            x = sgn * reach * (k / scan) ** 2
            fx = right(self.rotated_right(pose, x))
            hit = ~found & ((fx <= 0) == gap)
            b = np.where(hit, x, b)
            fb = np.where(hit, fx, fb)
            keep = ~found & ~hit
            a = np.where(keep, x, a)
            fa = np.where(keep, fx, fa)
            found |= hit
            if found.all():
                break
        ok = found
        b, fb = np.where(ok, b, a), np.where(ok, fb, fa)
        idx = np.flatnonzero(ok)
        root = np.full(c0.shape, np.nan)
        if idx.size:
            def closing(x, i):
                return right(self.rotated_right(_take_pose(pose, i), x), i)

            root[idx], _ = refine_brackets(closing, a[idx], b[idx], fa[idx], fb[idx], (idx,),
                                           xtol=1e-15, maxiter=iterations)
        return root


class _TableKinematics:
    """The engine's kinematics with its table inverse of F (what :func:`rim_arcs` needs)."""

    def __init__(self, engine: ClearanceEngine):
        self.engine = engine
        self.design = engine.design

    def pose_at_phi(self, phi) -> Pose:
        return self.engine.poses(phi)


@dataclass(frozen=True)
class PoseFrame:
    """The pose-only quantities of the clearance (:meth:`ClearanceEngine.pose_frame`), per
    pose: the CS circle centres (C, 2, M) and line normals (L, 2, M) in S1, the CS corners in
    S1 (V, M, 2), and ``cos``, ``sin`` of the pose's turn ``psi`` (M,)."""

    centres: np.ndarray
    normals: np.ndarray
    corners: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    def take(self, i) -> "PoseFrame":
        return PoseFrame(self.centres[:, :, i], self.normals[:, :, i], self.corners[:, i],
                         self.cos[i], self.sin[i])


def _candidate_kernel():
    """:func:`gearcad.core.kernels._candidate_points` compiled, or None where the compiled
    kernels are off (:func:`gearcad.core.kernels.compiled`: numba missing or
    ``GEARCAD_PURE``)."""
    ns = kernels.compiled()
    return None if ns is None else ns._candidate_points


def _compiled_candidates(kernel, pose: Pose, fs: _FSPieces, frame: "PoseFrame"):
    """The candidates of :meth:`ClearanceEngine._candidates` in S2 by the compiled loop:
    pose index (K,), x2 (K,), y2 (K,)."""
    M = pose.psi.size
    ends = np.ascontiguousarray(np.stack(fs.ends), dtype=float)
    na = len(fs.arcs)
    arc_c, arc_r, arc_sd, arc_ed, arc_sg = _arc_arrays(fs, M)
    line_a = np.array([a for a, _ in fs.lines], dtype=float).reshape(-1, 2)
    line_d = np.array([b - a for a, b in fs.lines], dtype=float).reshape(-1, 2)
    line_l2 = np.array([float((b - a) @ (b - a)) for a, b in fs.lines], dtype=float)
    cen = np.ascontiguousarray(frame.centres, dtype=float)
    nor = np.ascontiguousarray(frame.normals, dtype=float)
    most = M * (ends.shape[0] + 2 * na * (cen.shape[0] + nor.shape[0])
                + line_l2.size * cen.shape[0])
    idx = np.empty(most, dtype=np.intp)
    x2, y2 = np.empty(most), np.empty(most)
    k = kernel(ends, arc_c, arc_r, arc_sd, arc_ed, arc_sg, cen, nor, line_a, line_d, line_l2,
               np.ascontiguousarray(frame.cos, dtype=float),
               np.ascontiguousarray(frame.sin, dtype=float),
               np.ascontiguousarray(pose.o2[0], dtype=float),
               np.ascontiguousarray(pose.o2[1], dtype=float), idx, x2, y2)
    return idx[:k], x2[:k], y2[:k]


def _arc_arrays(fs: _FSPieces, M: int):
    """The FS arcs as arrays per pose: centres (A, M, 2), radii (A, M), start and end
    directions (A, M, 2) and senses (A,)."""
    na = len(fs.arcs)
    arc_c, arc_sd, arc_ed = np.empty((na, M, 2)), np.empty((na, M, 2)), np.empty((na, M, 2))
    arc_r, arc_sg = np.empty((na, M)), np.empty(na)
    for a, (cx0, cy0, ra, sd, ed, sg) in enumerate(fs.arcs):
        arc_c[a, :, 0], arc_c[a, :, 1], arc_r[a] = cx0, cy0, ra
        arc_sd[a], arc_ed[a], arc_sg[a] = sd, ed, sg
    return arc_c, arc_r, arc_sd, arc_ed, arc_sg


def _corner_kernel():
    """:func:`gearcad.core.kernels._corner_distances` compiled, or None
    (:func:`_candidate_kernel`)."""
    ns = kernels.compiled()
    return None if ns is None else ns._corner_distances


def _compiled_corners(kernel, q, fs: _FSPieces, rim: RimArcs, profile) -> np.ndarray:
    """:meth:`ClearanceEngine._corner_clearance` with the distances from the compiled loop."""
    V, M = q.shape[:2]
    arcs = _arc_arrays(fs, M)
    line_a = np.array([a for a, _ in fs.lines], dtype=float).reshape(-1, 2)
    line_b = np.array([b for _, b in fs.lines], dtype=float).reshape(-1, 2)
    where = np.empty(V * M, dtype=np.intp)
    dist = np.empty(V * M)
    k = kernel(np.ascontiguousarray(q, dtype=float),
               np.ascontiguousarray(rim.end[:, 0], dtype=float), line_a, line_b, *arcs,
               where, dist)
    where, dist = where[:k], dist[:k]
    pose_i = where % M
    qf = q.reshape(-1, 2)
    x, y = qf[where, 0], qf[where, 1]
    inside = inside_side(profile, x, y, rim.joint[pose_i, 1], rim.center_y[pose_i],
                         rim.radius[pose_i])
    out = np.full(V * M, np.inf)
    out[where] = np.where(inside, -dist, dist)
    return out.reshape(V, M)


def _fill_pose(pose: Pose, mask: np.ndarray, other: Pose) -> Pose:
    """``pose`` with the poses at ``mask`` taken from ``other`` (in order)."""
    def put(a, b):
        a = a.copy()
        a[..., mask] = b
        return a

    return Pose(t=put(pose.t, other.t), phi=put(pose.phi, other.phi),
                phi1=put(pose.phi1, other.phi1), rho=put(pose.rho, other.rho),
                gamma=put(pose.gamma, other.gamma), mu=put(pose.mu, other.mu),
                psi=put(pose.psi, other.psi), psi_t=put(pose.psi_t, other.psi_t),
                o2=put(pose.o2, other.o2), o2_t=put(pose.o2_t, other.o2_t))


def _take_pose(pose: Pose, i) -> Pose:
    """The poses at indices (or a slice) ``i``."""
    return Pose(t=pose.t[i], phi=pose.phi[i], phi1=pose.phi1[i], rho=pose.rho[i],
                gamma=pose.gamma[i], mu=pose.mu[i], psi=pose.psi[i], psi_t=pose.psi_t[i],
                o2=pose.o2[:, i], o2_t=pose.o2_t[:, i])


# ---------------------------------------------------------------------------------------------
# the sweep over teeth and WG angles


def wg_angles(design, n: int) -> np.ndarray:
    """``n`` WG turns relative to the CS, rad, over one lobe period of the tooth pattern
    (a tooth passes through a whole lobe while the WG turns ``(2 pi / lobes) z1 / z2``),
    end point excluded."""
    span = 2 * math.pi / design.lobes * design.z1 / design.z2
    return np.arange(n) * span / n


def tooth_phi(design, teeth, theta) -> np.ndarray:
    """Undeformed position of tooth ``i`` at WG turn ``theta``: ``2 pi i / z1 + (z2/z1) theta``
    (docs/theory.md section 6); shape (teeth, angles)."""
    teeth = np.asarray(teeth)[:, None]
    theta = np.asarray(theta)[None, :]
    return 2 * math.pi * teeth / design.z1 + design.z2 / design.z1 * theta


@dataclass(frozen=True)
class Sweep:
    theta: np.ndarray            # WG turns relative to the CS, rad (angles,)
    teeth: np.ndarray            # tooth indices (teeth,)
    phi: np.ndarray              # undeformed positions reduced to the lobe (teeth, angles)
    right: np.ndarray            # signed clearance, mm (teeth, angles)
    left: np.ndarray

    @property
    def both(self) -> np.ndarray:
        return np.minimum(self.right, self.left)


def lobe_min_clearance(profile, cs, design, n: int = 361) -> float:
    """Smallest signed clearance (mm) of an FS tooth ``profile`` of ``design`` against the CS
    flank ``cs`` over one lobe, both flanks, exact motion: every tooth passes through these
    positions, so this is the whole gear's (for example a toleranced FS against the nominal
    CS). A modified tooth: :func:`gearcad.checks.axial.nominal_min_clearance`."""
    from gearcad.core.kinematics import make_kinematics

    return engine_lobe_min_clearance(ClearanceEngine(profile, cs, make_kinematics(design,
                                                                                "exact")), n)


def engine_lobe_min_clearance(engine: "ClearanceEngine", n: int = 361) -> float:
    """:func:`lobe_min_clearance` of the tooth an engine holds."""
    lo, hi = engine.kin.lobe
    right, left = engine.clearance(np.linspace(lo, hi, n, endpoint=False))
    return float(min(right.min(), left.min()))


def tooth_period(design) -> int:
    """Teeth ``i`` and ``i + p`` stand at the same place of the lobe pattern at every WG turn
    (``2 pi p / z1`` is a whole number of lobe periods): ``p = z1 / gcd(z1, lobes)``."""
    return design.z1 // math.gcd(design.z1, design.lobes)


def sweep(engine: ClearanceEngine, angles: int = 181, teeth=None,
          by_period: bool = True) -> Sweep:
    """Clearance of ``teeth`` (default all) at ``angles`` WG turns over one lobe period. With
    ``by_period`` the clearances are computed once per class of teeth that stand at the same
    place of the lobe pattern (:func:`tooth_period`) and shared within it; ``False`` computes
    every tooth (the same numbers, to rounding of the reduced positions)."""
    d = engine.design
    key = None
    if teeth is None and by_period and sharing() and engine.profile is not None:
        key = (engine.shared_key(), repr(engine.profile), int(angles))
        hit = _SWEEPS.get(key)
        if hit is not None and hit[0] is engine.cs:
            _SWEEPS.move_to_end(key)
            sw = hit[1]
            return Sweep(theta=sw.theta.copy(), teeth=sw.teeth.copy(), phi=sw.phi.copy(),
                         right=sw.right.copy(), left=sw.left.copy())
    teeth = np.arange(d.z1) if teeth is None else np.asarray(teeth)
    theta = wg_angles(d, angles)
    phi = engine.reduce(tooth_phi(d, teeth, theta))
    if by_period:
        cls, inv = np.unique(np.asarray(teeth) % tooth_period(d), return_inverse=True)
        right, left = engine.clearance(engine.reduce(tooth_phi(d, cls, theta)))
        right, left = right[inv.ravel()], left[inv.ravel()]
    else:
        right, left = engine.clearance(phi)
    out = Sweep(theta=theta, teeth=teeth, phi=phi, right=right, left=left)
    if key is not None:
        _SWEEPS[key] = (engine.cs, Sweep(theta=theta.copy(), teeth=teeth.copy(), phi=phi.copy(),
                                         right=right.copy(), left=left.copy()))
        while len(_SWEEPS) > _SWEEPS_KEPT:
            _SWEEPS.popitem(last=False)
    return out

