"""Tooth trajectories in the CS frame (docs/theory.md section 6, first item).

The path in S2 (frame of CS space 0) of the FS tooth's tip corners A and A' and of its origin
O1 while the WG turns a quarter turn from the major axis: the WG turn relative to the CS is
``phi2 = (z1/z2) phi``, so ``phi`` runs from 0 to ``(z2/z1) pi/2``. The FS moves by the exact
kinematics. numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from gearcad.core.kinematics import ExactKinematics


def trajectories(kin: ExactKinematics, profile, n: int = 721) -> dict:
    """Paths (n, 2) in S2, mm, of ``A`` (right tip corner), ``A_left`` and ``origin``, with
    ``phi`` (tooth position, rad) and ``wg_turn`` (WG turn relative to the CS, rad)."""
    d = kin.design
    phi = np.linspace(0.0, d.z2 / d.z1 * math.pi / 2, n)
    pose = kin.pose_at_phi(phi)
    A = np.asarray(profile.A)
    pts = np.array([A, A * [-1.0, 1.0], [0.0, 0.0]])
    placed = pose.place(pts)
    return {"phi": phi, "wg_turn": d.z1 / d.z2 * phi, "A": placed[0], "A_left": placed[1],
            "origin": placed[2]}
