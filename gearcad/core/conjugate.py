"""Conjugate solve: every root of the meshing equation over one lobe, branch labels, and the
contact test (docs/theory.md section 4).

For each profile sample ``s`` the meshing function is scanned over a grid of the motion
parameter across one lobe (one matrix product for all samples), every sign change is
bracketed, and all brackets are refined together by a vectorised safeguarded secant iteration on the chosen
theory's form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.design import Design
from gearcad.core.kinematics import Kinematics, make_kinematics
from gearcad.core.meshing_equation import THEORIES, scan_matrix
from gearcad.core.profile import ToothProfile

DEFAULT_SCAN = 1024        # grid cells over one lobe
COVER_TOL = 1e-6           # mm: a root covered deeper than this by another tooth position is no
#                            contact. Shallower covers sit at the ends of contact regions, below
#                            the scale of meshing clearances (~1 um); each root's cover depth is
#                            reported, so a stricter reading is one comparison away.


@dataclass(frozen=True)
class Roots:
    """All roots of the meshing equation, one row each (right flank)."""

    s: np.ndarray          # arc length on the FS flank, mm
    segment: np.ndarray    # 0 convex, 1 tangent, 2 concave
    branch: np.ndarray     # 1, 2, ... counted from the major axis outward
    t: np.ndarray          # motion parameter at the root (phi1 exact, phi approximate)
    phi1: np.ndarray       # polar angle of the tooth origin, rad
    xy: np.ndarray         # (K, 2) conjugate point in S2, mm
    normal: np.ndarray     # (K, 2) common normal in S2 (out of the FS tooth)
    residual: np.ndarray   # meshing function at the root

    def __len__(self) -> int:
        return int(self.s.size)

    @property
    def radius(self) -> np.ndarray:
        return np.hypot(self.xy[:, 0], self.xy[:, 1])


def _scan_grid(kin: Kinematics, cells: int) -> np.ndarray:
    lo, hi = kin.lobe
    # half-cell offset keeps grid points off t = 0 and off the lobe ends
    return lo + (np.arange(cells) + 0.5) * (hi - lo) / cells


def flank_geometry(profile: ToothProfile, s: np.ndarray, flank: str = "right"):
    """Points, tangents, normals and segments of the right flank, or of its mirror image (the
    left flank, ``x1 -> -x1``; the tangent is turned so that the normal is still (-T_y, T_x))."""
    r1, tan1, nor1, _, seg = profile.evaluate(s)
    if flank == "left":
        r1 = r1 * [-1.0, 1.0]
        nor1 = nor1 * [-1.0, 1.0]
        tan1 = tan1 * [1.0, -1.0]
    elif flank != "right":
        raise ValueError(f"flank = {flank!r}: must be 'right' or 'left'")
    return r1, tan1, nor1, seg


def solve_roots(design: Design, profile: ToothProfile, s: np.ndarray, principle="exact",
                theory="envelope", cells: int = DEFAULT_SCAN, kin: Kinematics | None = None,
                xtol: float = 1e-14, flank: str = "right") -> Roots:
    """Every root over one lobe for every sample ``s`` (vectorised bracketing + refinement)."""
    if theory not in THEORIES:
        raise ValueError(f"theory = {theory!r}: must be 'envelope' or 'kinematic'")
    kin = kin if kin is not None else make_kinematics(design, principle)
    s = np.asarray(s, dtype=float)
    r1, tan1, nor1, seg = flank_geometry(profile, s, flank)
    grid = _scan_grid(kin, cells)
    pose = kin.pose(grid, increasing=True)
    f = scan_matrix(r1[:, 0], r1[:, 1], nor1[:, 0], nor1[:, 1], pose.psi, pose.psi_t,
                    pose.o2_t[0], pose.o2_t[1])
    sign = np.signbit(f)
    flat = np.flatnonzero(np.logical_xor(sign[:, 1:], sign[:, :-1]))
    i_s, i_t = np.divmod(flat, cells - 1)
    t_lo, t_hi = grid[i_t], grid[i_t + 1]
    anchor_t = t_lo
    anchor_F = pose.phi[i_t]
    eq = THEORIES[theory]
    use_tangent = theory == "envelope"
    a1 = tan1 if use_tangent else nor1

    def fun(t, x1, y1, ax, ay, g0, f0):
        p = kin.pose(t, anchor=(g0, f0))
        return eq(x1, y1, ax, ay, p.psi, p.psi_t, p.o2_t[0], p.o2_t[1])

    args = (r1[i_s, 0], r1[i_s, 1], a1[i_s, 0], a1[i_s, 1], anchor_t, anchor_F)
    t_root, f_root = refine_brackets(fun, t_lo, t_hi, f[i_s, i_t], f[i_s, i_t + 1], args, xtol)
    p = kin.pose(t_root, anchor=(anchor_t, anchor_F))
    sel = r1[i_s]
    c, sn = np.cos(p.psi), np.sin(p.psi)
    xy = np.stack([sel[:, 0] * c + sel[:, 1] * sn + p.o2[0],
                   -sel[:, 0] * sn + sel[:, 1] * c + p.o2[1]], axis=1)
    nn = nor1[i_s]
    n2 = np.stack([nn[:, 0] * c + nn[:, 1] * sn, -nn[:, 0] * sn + nn[:, 1] * c], axis=1)
    # branches: per sample, roots ordered by distance from the major axis
    order = np.lexsort((np.abs(t_root), i_s))
    i_s, t_root = i_s[order], t_root[order]
    first = np.r_[0, np.flatnonzero(np.diff(i_s)) + 1]
    counts = np.diff(np.r_[first, i_s.size])
    branch = np.arange(i_s.size) - np.repeat(first, counts) + 1
    return Roots(s=s[i_s], segment=seg[i_s], branch=branch, t=t_root, phi1=p.phi1[order],
                 xy=xy[order], normal=n2[order], residual=f_root[order])


def refine_brackets(fun, a, b, fa, fb, args, xtol: float = 1e-14, maxiter: int = 60):
    """Vectorised safeguarded secant refinement of brackets [a, b] with ``fa * fb < 0``.

    Each step is the secant through the last two iterates (order 1.6); a step that would leave
    the current bracket falls back to regula falsi on the bracket, and the bracket shrinks to
    keep a sign change, so every root stays inside its scan cell. The scan values may come
    from a different, algebraically identical form of ``fun``: only their signs and sizes at
    the bracket ends are used to start."""
    a = np.asarray(a, dtype=float).copy()
    b = np.asarray(b, dtype=float).copy()
    fa = np.asarray(fa, dtype=float).copy()
    fb = np.asarray(fb, dtype=float).copy()
    # previous and current iterates: start from the bracket ends
    xp, fp = a.copy(), fa.copy()
    x, fx = b.copy(), fb.copy()
    active = np.arange(a.size)
    for _ in range(maxiter):
        if active.size == 0:
            break
        aa, bb, ffa, ffb = a[active], b[active], fa[active], fb[active]
        x0, f0, x1, f1 = xp[active], fp[active], x[active], fx[active]
        den = f1 - f0
        sec = x1 - f1 * (x1 - x0) / np.where(den != 0, den, 1.0)
        lo, hi = np.minimum(aa, bb), np.maximum(aa, bb)
        ok = (den != 0) & (sec > lo) & (sec < hi)
        dab = ffb - ffa
        falsi = bb - ffb * (bb - aa) / np.where(dab != 0, dab, 1.0)
        c = np.where(ok, sec, np.where(dab != 0, falsi, 0.5 * (aa + bb)))
        fc = fun(c, *(v[active] for v in args))
        same_as_a = np.signbit(fc) == np.signbit(ffa)
        a[active] = np.where(same_as_a, c, aa)
        fa[active] = np.where(same_as_a, fc, ffa)
        b[active] = np.where(same_as_a, bb, c)
        fb[active] = np.where(same_as_a, ffb, fc)
        xp[active], fp[active] = x1, f1
        x[active], fx[active] = c, fc
        # the next secant step, predicted: when it is below xtol the root is found
        dfc = fc - f1
        nxt = np.abs(fc * (c - x1) / np.where(dfc != 0, dfc, 1.0))
        done = ((np.abs(c - x1) <= xtol) | (fc == 0) | (np.abs(bb - aa) <= xtol)
                | ((dfc != 0) & (nxt <= xtol)))
        active = active[~done]
    return x, fx


# ---------------------------------------------------------------------------------------------
# contact test


def max_depth(kin: Kinematics, profile: ToothProfile, points: np.ndarray,
              cells: int = 720, chunk: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Deepest penetration of S2 ``points`` into the FS tooth over every pose of one lobe.

    A coarse scan over ``cells`` poses with the cheap horizontal depth finds candidates; a point
    deeper there than ``COVER_TOL / 0.5`` is covered for sure (the flank normal is within 60
    degrees of horizontal, so the true depth is at least half the horizontal one). For the
    others the best cell and the best cell away from it are refined by a golden-section search
    on the true signed distance. Returns ``(depth, t_at_max)``: the deepest penetration in mm
    (Euclidean, to the nearest piece of the FS outline, for every point the refinement visits;
    the horizontal depth for the clearly covered rest) and where it occurs.
    """
    grid = _scan_grid(kin, cells)
    pose = kin.pose(grid)
    dt = grid[1] - grid[0]
    best = np.empty(len(points))
    best_t = np.empty(len(points))
    idx = np.arange(cells)
    for lo in range(0, len(points), chunk):
        pts = points[lo:lo + chunk]
        q = pose.to_tooth(pts)
        d = profile.depth(q[..., 0], q[..., 1])
        k1 = np.argmax(d, axis=1)
        rows = np.arange(len(pts))
        best[lo:lo + len(pts)] = d[rows, k1]
        best_t[lo:lo + len(pts)] = grid[k1]
        open_ = np.flatnonzero(d[rows, k1] <= 2 * COVER_TOL)
        if open_.size == 0:
            continue
        d_open = d[open_]
        far = np.abs(idx[None, :] - k1[open_, None]) > 2
        k2 = np.argmax(np.where(far, d_open, -np.inf), axis=1)
        sub = pts[open_]
        out_d = np.full(open_.size, -np.inf)
        out_t = np.zeros(open_.size)
        for k in (k1[open_], k2):
            t_opt, d_opt = _golden_max(kin, profile, sub, grid[k] - dt, grid[k] + dt,
                                       grid[k] - dt)
            better = d_opt > out_d
            out_d = np.where(better, d_opt, out_d)
            out_t = np.where(better, t_opt, out_t)
        best[lo + open_] = out_d
        best_t[lo + open_] = out_t
    return best, best_t


def _golden_max(kin, profile, pts, a, b, g0, iters: int = 28):
    """Vectorised golden-section search for the largest depth of ``pts`` for ``t`` in [a, b]."""
    anchor = (g0, kin.F(g0)) if kin.principle == "exact" else None

    def depth_at(t):
        p = kin.pose(t, anchor=anchor)
        c, s = np.cos(p.psi), np.sin(p.psi)
        dx, dy = pts[:, 0] - p.o2[0], pts[:, 1] - p.o2[1]
        return profile.signed_distance(dx * c - dy * s, dx * s + dy * c)

    invphi = (math.sqrt(5) - 1) / 2
    c = b - invphi * (b - a)
    d = a + invphi * (b - a)
    fc, fd = depth_at(c), depth_at(d)
    for _ in range(iters):
        left = fc > fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new = np.where(left, b - invphi * (b - a), a + invphi * (b - a))
        f_new = depth_at(new)
        c, d = np.where(left, new, d), np.where(left, c, new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
    return np.where(fc > fd, c, d), np.maximum(fc, fd)
