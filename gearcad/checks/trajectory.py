"""Tooth trajectories in the CS frame (docs/theory.md section 6, first item).

The path in S2 (frame of CS space 0) of the FS tooth's tip corners A and A', of its origin
O1, and of the root: the joint E where the right flank meets the rim and the rim point M
midway to the next tooth (:mod:`gearcad.core.rim`), while the WG turns a quarter turn from the major axis: the WG turn relative to the CS is
``phi2 = (z1/z2) phi``, so ``phi`` runs from 0 to ``(z2/z1) pi/2``. The FS moves by the exact
kinematics. numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from gearcad.checks.clearance import sharing
from gearcad.core.geometry2d import s1_to_s2
from gearcad.core.kinematics import ExactKinematics
from gearcad.core.rim import rim_arcs


def trajectories(kin: ExactKinematics, profile, n: int = 721) -> dict:
    """Paths (n, 2) in S2, mm, of ``A`` (right tip corner), ``A_left``, ``origin``, ``E``
    (flank-rim joint) and ``M`` (rim midway to the next tooth), with
    ``phi`` (tooth position, rad) and ``wg_turn`` (WG turn relative to the CS, rad)."""
    d = kin.design
    phi = np.linspace(0.0, d.z2 / d.z1 * math.pi / 2, n)
    pose = kin.pose_at_phi(phi)
    A = np.asarray(profile.A)
    pts = np.array([A, A * [-1.0, 1.0], [0.0, 0.0]])
    placed = pose.place(pts)
    # the rim's own poses at phi are these (the same solve of the same positions)
    rim = rim_arcs(kin, profile, phi, ahead=True, pose0=pose if sharing() else None)

    def put(q):
        return np.column_stack(s1_to_s2(q[:, 0], q[:, 1], pose.psi, pose.o2[0], pose.o2[1]))

    return {"phi": phi, "wg_turn": d.z1 / d.z2 * phi, "A": placed[0], "A_left": placed[1],
            "origin": placed[2], "E": put(rim.joint), "M": put(rim.end)}
