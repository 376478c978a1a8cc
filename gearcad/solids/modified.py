"""The modified flexspline toothing as a solid (docs/theory.md, "Tooth modifications").

Each axial section's outline is built from its own exact profile (radial shift, thinning, tip
relief: :func:`gearcad.core.modification.section_profile`); the sections at the front end face,
at the nominal section and at the rear end face carry the same pieces in the same order, so the
tooth surface between two of them is one ruled face per piece (OCCT ``ThruSections``, ruled).
With a linear law that is the law exactly: every piece only translates radially from section to
section. Without an axial law the one modified section is extruded as the plain rim is.
"""

from __future__ import annotations

import math

import numpy as np

from gearcad.core.geometry2d import Arc, Line
from gearcad.solids.outline import Piece, _repeat, _rot, _shift, signed_area


def section_tooth_pieces(profile, r_m: float) -> list[Piece]:
    """One FS pitch of a (modified) section in the gear frame: left flank (root -> tip corner,
    chamfer included), tip circle, right flank, root circle to the next tooth."""
    chain = profile.full_chain() if hasattr(profile, "full_chain") else profile.flank_chain()
    right = [_shift(p, r_m) for p in chain]
    left = [p.mirrored().reversed() for p in reversed(right)]
    r_tip = math.hypot(*right[0].start)
    tip = Arc((0.0, 0.0), r_tip, left[-1].end, right[0].start)
    n = len(right)
    relieved = n == 4
    out = []
    for i, p in enumerate(left):          # conc', BC', conv'(, chamfer')
        out.append(Piece(p, i < 2))
    out.append(Piece(tip, False))
    for i, p in enumerate(right):         # (chamfer,) conv, BC, conc
        k = i - (1 if relieved else 0)
        out.append(Piece(p, 0 <= k < 2))
    pitch_angle = None
    del pitch_angle
    return out


def section_positions(mod, face_width: float) -> list[float]:
    """Axial positions (from the front end face) of the sections the modified rim is built
    through: both end faces and the nominal section for a linear law, 9 levels for a crowned
    one, the two end faces where the tooth is the same along the face."""
    law = mod.law
    if mod.axial == "none" or not any(law.end_values.values()):
        return [0.0, face_width]
    if law.shape == "crowned":
        return [float(z) for z in np.linspace(0.0, face_width, 9)]
    return [0.0, float(mod.nominal_z), face_width]


def section_tooth_closed(profile, r_m: float) -> list[Piece]:
    """One tooth of a (modified) section closed by its root circle arc (for the DXF)."""
    tooth = section_tooth_pieces(profile, r_m)
    r_root = math.hypot(*tooth[-1].prim.end)
    base = Arc((0.0, 0.0), r_root, tooth[-1].prim.end, tooth[0].prim.start)
    return tooth + [Piece(base, False)]


def section_outline(profile, r_m: float, z1: int) -> list[Piece]:
    tooth = section_tooth_pieces(profile, r_m)
    pitch = 2 * math.pi / z1
    r_root = math.hypot(*tooth[-1].prim.end)
    root = Arc((0.0, 0.0), r_root, tooth[-1].prim.end, _rot(tooth[0].prim.start, pitch))
    return _repeat(tooth + [Piece(root, False)], pitch, z1)


def ccw(pieces, K):
    return pieces if signed_area(pieces) > 0 else K.reverse_pieces(pieces)


def tip_radius(profile, r_m: float) -> float:
    tc = profile.tip_corner if getattr(profile, "tip_corner", None) else profile.A
    return math.hypot(tc[0], tc[1] + r_m)


def root_radius(profile, r_m: float) -> float:
    return math.hypot(profile.D[0], profile.D[1] + r_m)


def lofted_rim(outlines: list, zs: list, r_bore: float, K):
    """One solid: the outer outlines at ``zs`` joined by ruled faces, closed by planar caps,
    with the bore cut."""
    from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt

    mk = BRepOffsetAPI_ThruSections(True, True, 1e-7)
    for pieces, z in zip(outlines, zs):
        mk.AddWire(K.outline_wire(ccw(pieces, K), z))
    mk.CheckCompatibility(False)
    mk.Build()
    if not mk.IsDone():
        raise RuntimeError("the ruled loft between the sections failed")
    outer = mk.Shape()
    h = zs[-1] - zs[0]
    bore = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, zs[0] - 1.0), gp_Dir(0, 0, 1)), r_bore,
                                    h + 2.0).Shape()
    return K.single_solid(K.cut(outer, bore, curved=True), "flexspline rim")


def volume_integral(outline_area, zs: list, r_bore: float) -> float:
    """Independent volume of the rim: Simpson's rule of the section areas on each ruled span
    (``outline_area(z)`` the area inside a section's outer outline), less the bore."""
    vol = 0.0
    for z0, z1 in zip(zs[:-1], zs[1:]):
        zm = 0.5 * (z0 + z1)
        vol += (z1 - z0) / 6 * (outline_area(z0) + 4 * outline_area(zm) + outline_area(z1))
    return vol - math.pi * r_bore ** 2 * (zs[-1] - zs[0])


__all__ = ["lofted_rim", "section_outline", "section_positions", "section_tooth_closed",
           "section_tooth_pieces", "tip_radius",
           "root_radius", "volume_integral", "Line", "np"]
