"""The assembly as it runs: the flexspline rim deformed by the wave generator at WG angle 0.

Each FS tooth is placed as a rigid body by the exact kinematics (docs/theory.md section 3) at
its undeformed position ``phi_i = 2 pi i / z1`` on the deformed neutral curve; neighbouring
teeth are joined at the root by a circular arc through the placed mid-point of the root arc;
the bore is the deformed neutral curve offset inward by the rim half-thickness ``ds`` (the same
curve the WG bearing's outer ring is built to). The result is the toothed rim (z = 0 .. face
width) as one valid solid, in mesh with the CS and around the cam and bearing, which are already
built in place (major axis along +y).

Transition: the deformed rim spans the face width only. The wall, diaphragm and hub above it
(z > face width) are drawn round, as manufactured; in the running gear the wall carries the
deformation from the rim into the round diaphragm (the coning the check's face-width sections
model), which this assembly does not draw.
"""

from __future__ import annotations

import math

import numpy as np

from gearcad.core.errors import BuildError
from gearcad.core.geometry2d import Arc, Line, _rot
from gearcad.solids import kernel as K
from gearcad.solids.outline import Piece, fs_tooth_pieces


def _place_point(p, r_m: float, psi: float, o2, beta: float):
    """Gear-frame point of tooth 0 -> S1 -> S2 by the pose -> the CS frame (rotation beta)."""
    q = _rot((p[0], p[1] - r_m), psi)
    return _rot((q[0] + o2[0], q[1] + o2[1]), beta)


def _place(prim, r_m, psi, o2, beta):
    f = lambda p: _place_point(p, r_m, psi, o2, beta)  # noqa: E731
    if isinstance(prim, Arc):
        return Arc(f(prim.center), prim.radius, f(prim.start), f(prim.end))
    if isinstance(prim, Line):
        return Line(f(prim.start), f(prim.end))
    raise TypeError(type(prim))


def _arc3(a, m, b) -> Arc | Line:
    """The circular arc from ``a`` through ``m`` to ``b`` (a line when they are collinear)."""
    ax, ay = a
    bx, by = b
    mx, my = m
    d = 2 * (ax * (my - by) + mx * (by - ay) + bx * (ay - my))
    if abs(d) < 1e-15:
        return Line(a, b)
    ux = ((ax**2 + ay**2) * (my - by) + (mx**2 + my**2) * (by - ay)
          + (bx**2 + by**2) * (ay - my)) / d
    uy = ((ax**2 + ay**2) * (bx - mx) + (mx**2 + my**2) * (ax - bx)
          + (bx**2 + by**2) * (mx - ax)) / d
    return Arc((ux, uy), math.hypot(ax - ux, ay - uy), a, b)


def _frames(kin, design, positions, teeth: bool = True) -> list[tuple[float, tuple, float]]:
    """(psi, o2, beta) per undeformed position at WG angle 0: the exact pose in the frame S2
    and that frame's angle ``beta`` clockwise from +y. For teeth (``phi`` a whole number of FS
    pitches) S2 is the frame of the CS tooth space the tooth meets and ``beta`` a whole number
    of CS pitches (checked, then taken exactly)."""
    lobe = 2 * math.pi / design.lobes
    phi = np.asarray(positions, float)
    red = (phi + lobe / 2) % lobe - lobe / 2
    pose = kin.pose_at_phi(red)
    pitch2 = 2 * math.pi / design.z2
    # the tooth origin's polar angle in the WG frame (= the CS frame at WG angle 0) is phi1
    # plus the whole lobes taken off; gamma is the same angle in the frame of the space it meets
    phi1 = pose.phi1 + (phi - red)
    beta = phi1 - pose.gamma
    if teeth:
        k = np.round(beta / pitch2)
        off = float(np.max(np.abs(beta - k * pitch2))) if len(k) else 0.0
        if off > 1e-9:
            raise BuildError(f"meshing assembly: tooth frames off the CS pitch by {off:.2e} rad")
        beta = k * pitch2
    return [(float(pose.psi[j]), (float(pose.o2[0, j]), float(pose.o2[1, j])),
             float(beta[j])) for j in range(len(phi))]


def deformed_fs_outline(analysis) -> list[Piece]:
    """The outer outline of the deformed FS rim at WG angle 0, clockwise: z1 placed teeth and
    z1 root arcs."""
    from gearcad.core.kinematics import make_kinematics

    d = analysis.design
    kin = make_kinematics(d, "exact")
    tooth = fs_tooth_pieces(analysis.profile, d.r_m)
    pitch = 2 * math.pi / d.z1
    r_root = math.hypot(*tooth[-1].prim.end)
    # the root arc's mid-point rides on the neutral curve half a pitch on from each tooth
    teeth = _frames(kin, d, pitch * np.arange(d.z1))
    mids = _frames(kin, d, pitch * (np.arange(d.z1) + 0.5), teeth=False)
    out: list[Piece] = []
    placed = []
    for psi, o2, beta in teeth:
        placed.append([_place(p.prim, d.r_m, psi, o2, beta) for p in tooth])
    for i in range(d.z1):
        for prim in placed[i]:
            out.append(Piece(prim, False))
        a = placed[i][-1].end
        b = placed[(i + 1) % d.z1][0].start
        psi, o2, beta = mids[i]
        m = _place_point((0.0, r_root), d.r_m, psi, o2, beta)
        out.append(Piece(_arc3(a, m, b), False))
    return out


def deformed_rim(analysis, dims):
    """The deformed toothed rim as one valid OCCT solid (z = 0 .. face width) and its
    volume."""
    f = dims.flexspline
    outer = deformed_fs_outline(analysis)
    from gearcad.solids.parts import cam_outline

    bore, _ = cam_outline(analysis.kinematics.model, dims.wave_generator.offset_fs_bore)
    with K.kernel_step("meshing assembly: deformed flexspline rim"):
        w_out = K.outline_wire(K.reverse_pieces(outer))
        w_in = K.outline_wire(K.reverse_pieces(bore))
        face = K.planar_face(w_out, [w_in])
        solid = K.single_solid(K.prism(face, f.face_width), "deformed flexspline rim")
    vol = K.check_valid(solid, "deformed flexspline rim")
    return solid, vol


def _lateral_faces(shape):
    """Faces of an extrusion that are not normal to the axis, with the polar angle of their
    centre (clockwise from +y, as the gear frames count)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepGProp import BRepGProp
    from OCP.GeomAbs import GeomAbs_Plane
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = []
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        s = BRepAdaptor_Surface(f)
        if not (s.GetType() == GeomAbs_Plane and abs(s.Plane().Axis().Direction().Z()) > 0.5):
            g = GProp_GProps()
            BRepGProp.LinearProperties_s(f, g)
            c = g.CentreOfMass()
            out.append((f, math.atan2(c.X(), c.Y()), math.hypot(c.X(), c.Y())))
        ex.Next()
    return out


def _compound(faces):
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    b = BRep_Builder()
    c = TopoDS_Compound()
    b.MakeCompound(c)
    for f in faces:
        b.Add(c, f)
    return c


def kernel_distances(rim, cs, design, teeth) -> dict[int, float]:
    """Minimum distance (mm, BRepExtrema_DistShapeShape) between each FS tooth ``teeth`` of the
    deformed rim and the CS ring, measured on the lateral faces within three CS pitches of the
    tooth (the faces farther away are farther than a tooth height). 0 where they touch or
    overlap."""
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape

    pitch1, pitch2 = 2 * math.pi / design.z1, 2 * math.pi / design.z2
    fs = _lateral_faces(rim)
    csf = _lateral_faces(cs)
    out = {}
    for i in teeth:
        # tooth i sits near the polar angle of its undeformed position plus the deformation's
        # tangential shift, well inside a window of one FS pitch around 2 pi i / z1
        centre = 2 * math.pi * i / design.z1

        def near(a, w):
            return abs((a - centre + math.pi) % (2 * math.pi) - math.pi) < w

        mine = [f for f, a, r in fs if near(a, 0.6 * pitch1) and r > design.r_m + 1e-3]
        theirs = [f for f, a, _ in csf if near(a, 3 * pitch2)]
        dss = BRepExtrema_DistShapeShape(_compound(mine), _compound(theirs))
        if not dss.IsDone():
            raise BuildError(f"BRepExtrema failed on tooth {i}")
        out[int(i)] = float(dss.Value())
    return out
