"""Linear coning of a cup flexspline: the 2D checks per face-width section.

In a cup FS the radial deformation grows along the face width from the diaphragm side (the
cup is a cone near the open end). The linear model takes the deformation proportional to the
distance from the diaphragm: with the nominal ``w0`` acting at the middle of the face width,
at distance ``L - b/2`` from the diaphragm (``L`` the cup length, ``b`` the face width, the
teeth at the open end), the front (open end), middle and rear sections see

    w_front = w0 L / (L - b/2),   w_middle = w0,   w_rear = w0 (L - b) / (L - b/2).

Explicit factors may be given instead. Each section runs the exact 2D engine with its own
``w0`` (the FS motion) against the one CS designed for the nominal ``w0``. numpy only.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from gearcad.checks.clearance import ClearanceEngine, sweep
from gearcad.core.design import flexspline_axial
from gearcad.core.kinematics import make_kinematics

SECTIONS = ("front", "middle", "rear")


def coning_factors(design, cup_length: float | None = None,
                   face_width: float | None = None) -> tuple[float, float, float]:
    """(front, middle, rear) factors on ``w0`` of the linear model (module docstring). Defaults:
    the flexspline's face width and length (:func:`gearcad.core.design.flexspline_axial`)."""
    b0, L0 = flexspline_axial(design)
    b = face_width or b0
    L = cup_length or L0
    mid = L - b / 2
    if mid <= 0:
        raise ValueError("cup length must exceed half the face width")
    return (L / mid, 1.0, (L - b) / mid)


def coning_check(design, profile, cs, factors, angles: int = 181,
                 backlash_teeth: int = 10, nominal=None, engines=None) -> list[dict]:
    """One 2D sweep per section; returns per section its summary and backlash table.
    ``nominal``: ``(engine, sweep)`` of the nominal ``w0`` at the same ``angles`` (the main
    check's), which a section of factor 1 uses instead of computing the same sweep again.
    ``engines``: one engine per section (a modified tooth per section,
    :func:`gearcad.checks.axial.section_engine`) instead of ``profile`` at each ``w0``; None
    for a section whose tooth is the nominal engine's."""
    out = []
    for i, (name, f) in enumerate(zip(SECTIONS, factors)):
        var = replace(design, w0=design.w0 * f)
        if nominal is not None and f == 1.0 and nominal[1].theta.size == angles and \
                (engines is None or engines[i] is None):
            eng, sw = nominal
        else:
            eng = (engines[i] if engines is not None and engines[i] is not None
                   else ClearanceEngine(profile, cs, make_kinematics(var, "exact")))
            sw = sweep(eng, angles)
        both = sw.both
        bl = eng.backlash(2 * math.pi * np.arange(backlash_teeth) / design.z1)
        k = np.unravel_index(int(np.argmin(both)), both.shape)
        out.append({"section": name, "factor": float(f), "w0": var.w0,
                    "min_clearance": float(both.min()),
                    "max_penetration": float(max(0.0, -both.min())),
                    "worst_tooth": int(sw.teeth[k[0]]), "worst_theta": float(sw.theta[k[1]]),
                    "worst_phi": float(sw.phi[k]),
                    "worst_flank": "right" if sw.right[k] <= sw.left[k] else "left",
                    "interfering_pairs": int((both < 0).sum()),
                    "backlash_right": [finite_or_none(x) for x in bl["backlash_right"]],
                    "backlash_left": [finite_or_none(x) for x in bl["backlash_left"]]})
    return out


def finite_or_none(v) -> float | None:
    """A float, or None where it is not finite (JSON has no NaN)."""
    v = float(v)
    return v if math.isfinite(v) else None
