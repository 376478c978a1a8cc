"""The FS rim between two teeth, in the tooth frame S1 (docs/theory.md section 2).

Between two teeth the FS root is the rim: the deformed neutral curve offset outward by ``ds``
along its normal. In the frame S1 of a tooth it passes through ``(0, ds)`` with a horizontal
tangent and falls below the line ``y1 = ds`` by about ``x1^2 / (2 R)`` (``R`` the local radius
of curvature). Per pose it is modelled as the circle through ``(0, ds)``, tangent there, and
through the exact rim point ``M`` midway (by neutral arc length, an undeformed angle ``pi/z1``)
to the neighbouring tooth: the point where that tooth's side ends too, so the two sides meet
on the rim without a gap. The cubic term it neglects is below ``4/27 |kappa'| x_M^3`` (tens of
nanometres at most in the design domain). At zero deformation it is the root circle of radius
``r_m + ds`` about the gear centre.

Root point D of the tooth (on ``y1 = ds``) lies above the rim curve. The tooth flank meets the
rim where **the concave arc, continued beyond D, meets the rim circle** (point E): the root
between teeth is the rim, and the flank runs on into it with a corner, without a fillet.

``rim_arcs(kin, profile, phi, ahead)`` gives, per pose, the rim circle ``(0, ds - R)``, ``R``,
the joint ``E``, the end ``M`` and the concave arc's polar angle at ``E``; ``ahead=True`` is
the rim towards the next tooth (the right side, ``x1 > 0``), ``False`` towards the previous one
(``x1 < 0``). Works with either kinematics (the pose of the mid point is taken at the same
instant: the CS rotation ``(z1/z2) phi`` of the studied tooth). numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.geometry2d import Arc, rotate, s2_to_s1


@dataclass(frozen=True)
class RimArcs:
    """The rim circle of one side of the tooth, per pose (arrays (M,) and (M, 2)), S1, mm."""

    radius: np.ndarray     # R: circle centre (0, ds - R)
    center_y: np.ndarray   # ds - R
    joint: np.ndarray      # E: the continued concave arc meets the rim circle
    end: np.ndarray        # M: the exact rim point midway to the neighbouring tooth
    t_joint: np.ndarray    # polar angle of E on the concave arc (r = Of - rho_f (cos t, sin t))

    def take(self, i) -> "RimArcs":
        return RimArcs(self.radius[i], self.center_y[i], self.joint[i], self.end[i],
                       self.t_joint[i])

    @property
    def drop_at_end(self) -> np.ndarray:
        """How far the rim at M lies below the line ``y1 = ds``, mm."""
        return self.center_y + self.radius - self.end[..., 1]


def rim_points_s1(kin, phi, ds: float, ahead: bool = True, offset=None,
                  pose0=None) -> np.ndarray:
    """Exact rim points in S1 of the tooth at undeformed position ``phi`` (M,): the neutral
    point at ``phi +- offset`` (default half a tooth pitch, ``pi/z1``) offset by ``ds`` along
    its normal, at the same instant. ``pose0``: the tooth's poses at ``phi`` where the caller
    has them. Returns (M, 2)."""
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    d = kin.design
    off = math.pi / d.z1 if offset is None else offset
    sign = 1.0 if ahead else -1.0
    p0 = kin.pose_at_phi(phi) if pose0 is None else pose0
    pm = kin.pose_at_phi(phi + sign * off)
    # the mid pose is at its own instant (CS turned by (z1/z2) (phi + off)); bring it back
    delta = d.z1 / d.z2 * sign * off
    px = pm.o2[0] + ds * np.sin(pm.psi)
    py = pm.o2[1] + ds * np.cos(pm.psi)
    qx, qy = rotate(px, py, delta)
    return np.stack(s2_to_s1(qx, qy, p0.psi, p0.o2[0], p0.o2[1]), axis=-1)   # S2 -> S1


def rim_arcs(kin, profile, phi, ahead: bool = True, pose0=None) -> RimArcs:
    """The rim circle and the flank-rim joint of one side at positions ``phi`` (module
    docstring). For ``ahead=False`` the points have ``x1 < 0``. ``pose0``: the tooth's poses
    at ``phi`` where the caller has them."""
    ds = profile.tooth.ds
    m = rim_points_s1(kin, phi, ds, ahead, pose0=pose0)
    x, dy = m[:, 0], m[:, 1] - ds
    dy = np.minimum(dy, -1e-15)                      # the rim is convex (always below ds)
    R = -(x * x + dy * dy) / (2 * dy)
    cy = ds - R
    e, t = joint_on_rim(profile, cy, R, ahead)
    return RimArcs(radius=R, center_y=cy, joint=e, end=m, t_joint=t)


def joint_on_rim(profile, center_y, radius, ahead: bool = True):
    """E: where the concave circle of the flank (centre ``Of``, mirrored for the left side)
    meets the rim circle about ``(0, center_y)`` of ``radius`` (arrays (M,)), the meeting
    nearer D; and the concave arc's polar angle there. Returns (E (M, 2), t (M,))."""
    cy = np.asarray(center_y, dtype=float)
    R = np.asarray(radius, dtype=float)
    ox, oy = profile.Of
    if not ahead:
        ox = -ox
    rf = profile.tooth.rho_f
    ddx, ddy = ox - 0.0, oy - cy
    dd = np.hypot(ddx, ddy)
    a = (R * R - rf * rf + dd * dd) / (2 * dd)
    h = np.sqrt(np.maximum(R * R - a * a, 0.0))
    ux, uy = ddx / dd, ddy / dd
    bx, by = a * ux, cy + a * uy
    cand = [np.stack([bx + h * -uy, by + h * ux], -1), np.stack([bx - h * -uy, by - h * ux], -1)]
    dxd = -profile.D[0] if not ahead else profile.D[0]
    dist = [np.hypot(c_[..., 0] - dxd, c_[..., 1] - profile.D[1]) for c_ in cand]
    e = np.where((dist[0] <= dist[1])[..., None], cand[0], cand[1])
    t = np.arctan2(oy - e[..., 1], (ox - e[..., 0]) * (1.0 if ahead else -1.0))
    return e, t


def root_joint(profile, r_m: float) -> tuple[float, float]:
    """E of the undeformed FS (S1, right side): the concave arc continued beyond D meets the
    root circle of radius ``r_m + ds`` about the gear centre ``(0, -r_m)``, which is the rim
    of :func:`rim_arcs` at zero deformation. The solids close the tooth there."""
    ds = profile.tooth.ds
    e, _ = joint_on_rim(profile, np.array([-r_m]), np.array([r_m + ds]))
    return float(e[0, 0]), float(e[0, 1])


def flank_to_rim(profile, r_m: float) -> list:
    """The right flank of the undeformed FS in S1 from the tip corner to E
    (:func:`root_joint`): the profile's flank (with its tip relief chamfer, if any) with the
    concave arc continued beyond D to the root circle."""
    chain = profile.full_chain() if hasattr(profile, "full_chain") else profile.flank_chain()
    last = chain[-1]
    return chain[:-1] + [Arc(last.center, last.radius, last.start, root_joint(profile, r_m))]


def rim_path_radius(kin, ds: float, cells: int = 4001) -> float:
    """Largest radius in S2 of the rim (the offset neutral curve) over one lobe, mm."""
    lo, hi = kin.lobe
    t = np.linspace(lo, hi, cells)
    p = kin.pose(t, increasing=True)
    x = p.o2[0] + ds * np.sin(p.psi)
    y = p.o2[1] + ds * np.cos(p.psi)
    return float(np.hypot(x, y).max())


def inside_side(profile, x, y, joint_y, center_y, radius):
    """Whether S1 points ``(x, y)`` (``x >= 0``: the right side; pass ``|x|`` for a whole
    cell) lie in the material of the tooth side: under the tip line and inside the flank (the
    concave arc continued below D down to the flank-rim joint E at height ``joint_y``), or
    under the rim circle about ``(0, center_y)`` of ``radius``. The span of the side is the
    caller's to apply."""
    th = profile.tooth
    ox, oy = profile.Of
    yc = np.clip(y, joint_y, profile.y_root)
    xf = ox - np.sqrt(np.maximum(th.rho_f ** 2 - (oy - yc) ** 2, 0.0))
    x_flank = np.where(y >= profile.y_root, profile.flank_x(y), xf)
    in_tooth = (y <= profile.y_tip) & (y >= joint_y) & (x <= x_flank)
    return in_tooth | (np.hypot(x, y - center_y) <= radius)

