"""Exact 2D meshing clearance between the placed FS tooth and the CS (theory.md section 6).

numpy/scipy only. Everything is in mm and rad.

Definitions
-----------
- The **right side** of the FS tooth is the open chain, in S1: half tip line ``(0, y_tip) -> A``,
  convex arc AB, tangent BC, concave arc CD, root line ``D -> (pi m / 2, ds)``. The left side is
  its mirror image. The kinematics and the CS are symmetric about ``x2 = 0``, so the left side
  at ``phi`` is the mirror image of the right side at ``-phi``: ``c_left(phi) = c_right(-phi)``.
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
  perpendicular from a CS arc's centre), and the CS corners measured to the FS side (sign from
  :meth:`ToothProfile.depth`). Where the side is clear this is exactly the minimum distance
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
from dataclasses import dataclass, replace

import numpy as np

from .geometry2d import Arc, Line, rotate_chain
from .kinematics import ExactKinematics, Pose

G1_TURN = 1e-9   # rad: corners turning less than this are treated as smooth


# ---------------------------------------------------------------------------------------------
# signed distance to a region bounded by a chain of arcs and lines


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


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
            turn[j] = float(_cross(ta[0], ta[1], tb[0], tb[1]))
        # vertex sign: +1 convex corner of the material (left turn), -1 reflex, 0 smooth/open
        self.vertex_sign = np.where(turn > G1_TURN, 1.0, np.where(turn < -G1_TURN, -1.0, 0.0))
        self.vertices = np.array([p.start for p in self.chain] + [self.chain[-1].end])

    def __call__(self, pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, dtype=float)
        px, py = pts[..., 0], pts[..., 1]
        dv = [np.hypot(px - vx, py - vy) for vx, vy in self.vertices]
        best = np.full(px.shape, np.inf)
        signed = np.zeros(px.shape)
        for j, prim in enumerate(self.chain):
            sx, sy = prim.start
            ex, ey = prim.end
            if isinstance(prim, Arc):
                cx, cy = prim.center
                sg = 1.0 if prim.sweep >= 0 else -1.0
                rx, ry = px - cx, py - cy
                r = np.hypot(rx, ry)
                on = ((sg * _cross(sx - cx, sy - cy, rx, ry) >= 0)
                      & (sg * _cross(rx, ry, ex - cx, ey - cy) >= 0))
                ext = sg * (r - prim.radius)
            else:
                dx, dy = ex - sx, ey - sy
                L2 = dx * dx + dy * dy
                u = ((px - sx) * dx + (py - sy) * dy) / L2
                on = (u >= 0) & (u <= 1)
                ext = -_cross(dx, dy, px - sx, py - sy) / math.sqrt(L2)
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


def fs_right_side(profile) -> list:
    """Right side of the FS tooth in S1 (see the module docstring)."""
    th = profile.tooth
    x_half = math.pi * profile.module / 2
    return [Line((0.0, profile.y_tip), profile.A), *profile.flank_chain(),
            Line(profile.D, (x_half, th.ds))]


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
    """FS side pieces as arrays in S1 for the candidate construction."""

    arcs: list      # (center, radius, start_dir, end_dir, sweep_sign)
    lines: list     # (start, end)
    ends: np.ndarray


def _fs_pieces(side: list) -> _FSPieces:
    arcs, lines = [], []
    for p in side:
        if isinstance(p, Arc):
            c = np.asarray(p.center)
            arcs.append((c, p.radius, np.subtract(p.start, c), np.subtract(p.end, c),
                         1.0 if p.sweep >= 0 else -1.0))
        else:
            lines.append((np.asarray(p.start), np.asarray(p.end)))
    ends = np.array([p.start for p in side] + [side[-1].end])
    return _FSPieces(arcs, lines, ends)


class ClearanceEngine:
    """Signed clearance of the FS tooth sides against a CS flank, vectorised over poses.

    ``kin`` must be the exact kinematics (the real motion); ``cs`` is the :class:`CSFlank` of
    either principle.
    """

    def __init__(self, profile, cs, kin: ExactKinematics, table_cells: int = 2049):
        self.profile = profile
        self.cs = cs
        self.kin = kin
        self.design = kin.design
        self.side = fs_right_side(profile)
        self.fs = _fs_pieces(self.side)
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
        self._g = np.linspace(lo - 0.05, hi + 0.05, table_cells)
        self._F = kin.F_sorted(self._g)

    # ---------------------------------------------------------------------------------------
    @property
    def lobe_period(self) -> float:
        return 2 * math.pi / self.design.lobes

    def reduce(self, phi) -> np.ndarray:
        """Undeformed positions reduced to the lobe around the major axis, [-pi/n, pi/n)."""
        p = self.lobe_period
        return (np.asarray(phi, dtype=float) + p / 2) % p - p / 2

    def poses(self, phi) -> Pose:
        """Exact poses at undeformed positions ``phi`` (inside one lobe): table start, then
        Newton on the anchored Gauss-Legendre F (to rounding)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        g = np.interp(phi, self._F, self._g)
        kin = self.kin
        for _ in range(3):
            k = np.clip(np.searchsorted(self._g, g), 1, len(self._g) - 1)
            k = np.where(np.abs(self._g[k - 1] - g) < np.abs(self._g[k] - g), k - 1, k)
            anchor = (self._g[k], self._F[k])
            g = g - (kin.F(g, anchor) - phi) / kin._dF(g)
        k = np.clip(np.searchsorted(self._g, g), 1, len(self._g) - 1)
        return kin.pose(g, anchor=(self._g[k], self._F[k]))

    # ---------------------------------------------------------------------------------------
    def _candidates(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """FS candidate points in S1, (M, C, 2), and their validity mask (M, C)."""
        c, s = np.cos(pose.psi), np.sin(pose.psi)
        ox, oy = pose.o2

        def to_s1(p):  # fixed S2 point -> S1 for every pose: (M, 2)
            dx, dy = p[0] - ox, p[1] - oy
            return np.stack([dx * c - dy * s, dx * s + dy * c], axis=-1)

        def dir_to_s1(v):
            return np.stack([v[0] * c - v[1] * s, v[0] * s + v[1] * c], axis=-1)

        M = pose.psi.size
        pts, ok = [], []
        for e in self.fs.ends:
            pts.append(np.broadcast_to(e, (M, 2)))
            ok.append(np.ones(M, bool))
        circle_centres = [to_s1(cc) for cc, _ in self.cs_circles]
        line_normals = []
        for a, b in self.cs_lines:
            t = (b - a) / np.hypot(*(b - a))
            line_normals.append(dir_to_s1(np.array([-t[1], t[0]])))
        for (ca, ra, sd, ed, sg) in self.fs.arcs:
            dirs = []
            for cc in circle_centres:
                v = cc - ca
                v = v / np.hypot(v[:, 0], v[:, 1])[:, None]
                dirs += [v, -v]
            for nrm in line_normals:
                dirs += [nrm, -nrm]
            for v in dirs:
                valid = ((sg * _cross(sd[0], sd[1], v[:, 0], v[:, 1]) >= 0)
                         & (sg * _cross(v[:, 0], v[:, 1], ed[0], ed[1]) >= 0))
                pts.append(ca + ra * v)
                ok.append(valid)
        for (a, b) in self.fs.lines:
            d = b - a
            L2 = float(d @ d)
            for cc in circle_centres:
                u = ((cc[:, 0] - a[0]) * d[0] + (cc[:, 1] - a[1]) * d[1]) / L2
                valid = (u > 0) & (u < 1)
                u = np.clip(u, 0, 1)
                pts.append(a + u[:, None] * d)
                ok.append(valid)
        return np.stack(pts, axis=1), np.stack(ok, axis=1)

    def _side_fs_distance(self, q: np.ndarray) -> np.ndarray:
        """Unsigned distance of S1 points (N, 2) to the FS right side."""
        return np.min([p.distance(q) for p in self.side], axis=0)

    def right_clearance(self, pose: Pose, chunk: int = 4096, witness: bool = False):
        """Signed clearance (mm) of the FS right side at each pose; with ``witness`` also the
        S1 point of the side where it is attained (NaN where a CS corner attains it)."""
        M = pose.psi.size
        out = np.empty(M)
        wit = np.full((M, 2), np.nan)
        for lo in range(0, M, chunk):
            sl = slice(lo, min(M, lo + chunk))
            p = _slice_pose(pose, sl)
            cand, ok = self._candidates(p)
            m = cand.shape[0]
            c, s = np.cos(p.psi)[:, None], np.sin(p.psi)[:, None]
            x2 = cand[..., 0] * c + cand[..., 1] * s + p.o2[0][:, None]
            y2 = -cand[..., 0] * s + cand[..., 1] * c + p.o2[1][:, None]
            vals = np.full(ok.shape, np.inf)
            vals[ok] = self.sdf(np.stack([x2[ok], y2[ok]], axis=-1))
            k = np.argmin(vals, axis=1)
            best = vals[np.arange(m), k]
            wit[sl] = cand[np.arange(m), k]
            # CS corners against the FS side (S1), sign from the FS material depth
            q = p.to_tooth(self.cs_corners)                      # (V, m, 2)
            qf = q.reshape(-1, 2)
            dq = self._side_fs_distance(qf)
            inside = (self.profile.depth(qf[:, 0], qf[:, 1]) > 0) & (qf[:, 0] >= 0)
            dq = np.where(inside, -dq, dq).reshape(q.shape[:2]).min(axis=0)
            corner_wins = dq < best
            best = np.where(corner_wins, dq, best)
            wit[sl][corner_wins] = np.nan
            out[sl] = best
        return (out, wit) if witness else out

    def clearance(self, phi, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """(right, left) signed clearance at undeformed positions ``phi`` (any shape)."""
        phi = np.asarray(phi, dtype=float)
        red = self.reduce(phi).ravel()
        both = np.concatenate([red, self.reduce(-red)])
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
        """Backlash of teeth at undeformed positions ``phi`` (theory.md section 6).

        Returns normal clearance and circumferential backlash (mm) of both sides."""
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        red = self.reduce(phi)
        both = np.concatenate([red, self.reduce(-red)])
        pose = self.poses(both)
        c0 = self.right_clearance(pose)
        delta = self._closing_rotation(pose, c0, iterations)
        n = red.size
        rp1 = self.design.r_p1
        return {"phi": phi, "clearance_right": c0[:n], "clearance_left": c0[n:],
                "backlash_right": delta[:n] * rp1, "backlash_left": delta[n:] * rp1,
                "rotation_right": delta[:n], "rotation_left": delta[n:]}

    def _closing_rotation(self, pose: Pose, c0: np.ndarray, iterations: int,
                          scan: int = 24) -> np.ndarray:
        """The smallest rotation that closes the gap (``c(delta) = 0``): a coarse scan for the
        first sign change (towards the CS flank for a gap, away from it for an interference),
        then a vectorised Illinois regula falsi on that bracket."""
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
            fx = self.right_clearance(self.rotated_right(pose, x))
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
        # orient so that fa > 0 >= fb
        swap = ~gap
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        fa, fb = np.where(swap, fb, fa), np.where(swap, fa, fb)
        side = np.zeros_like(a)
        for _ in range(iterations):
            den = fa - fb
            x = np.where(den > 0, (a * (-fb) + b * fa) / np.where(den > 0, den, 1.0),
                         0.5 * (a + b))
            x = np.clip(x, np.minimum(a, b), np.maximum(a, b))
            fx = self.right_clearance(self.rotated_right(pose, x))
            pos = fx > 0
            # Illinois: halve the stale end's value when the same end is kept twice
            a_new, fa_new = np.where(pos, x, a), np.where(pos, fx, fa)
            b_new, fb_new = np.where(pos, b, x), np.where(pos, fb, fx)
            fb_new = np.where(pos & (side > 0), 0.5 * fb_new, fb_new)
            fa_new = np.where(~pos & (side < 0), 0.5 * fa_new, fa_new)
            side = np.where(pos, 1.0, -1.0)
            a, fa, b, fb = a_new, fa_new, b_new, fb_new
            if not ok.any() or np.all(np.abs(fx[ok]) < 1e-13) or np.all(np.abs(b - a)[ok] < 1e-15):
                break
        root = np.where(np.abs(fa) < np.abs(fb), a, b)
        return np.where(ok, root, np.nan)


def _slice_pose(pose: Pose, sl: slice) -> Pose:
    return Pose(t=pose.t[sl], phi=pose.phi[sl], phi1=pose.phi1[sl], rho=pose.rho[sl],
                gamma=pose.gamma[sl], mu=pose.mu[sl], psi=pose.psi[sl],
                psi_t=pose.psi_t[sl], o2=pose.o2[:, sl], o2_t=pose.o2_t[:, sl])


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
    (theory.md section 6); shape (teeth, angles)."""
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


def sweep(engine: ClearanceEngine, angles: int = 181, teeth=None) -> Sweep:
    d = engine.design
    teeth = np.arange(d.z1) if teeth is None else np.asarray(teeth)
    theta = wg_angles(d, angles)
    phi = engine.reduce(tooth_phi(d, teeth, theta))
    right, left = engine.clearance(phi)
    return Sweep(theta=theta, teeth=teeth, phi=phi, right=right, left=left)

