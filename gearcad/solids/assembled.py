"""The assembly as it runs: the flexspline rim deformed by the wave generator at WG angle 0.

Each FS tooth is placed as a rigid body by the exact kinematics (docs/theory.md section 3) at
its undeformed position ``phi_i = 2 pi i / z1`` on the deformed neutral curve; neighbouring
teeth are joined at the root by a circular arc through the placed mid-point of the root arc;
the bore is the deformed neutral curve offset inward by ``ds`` (the same
curve the WG bearing's outer ring is built to). The result is the toothed rim (z = 0 .. face
width) as one valid solid, in mesh with the CS and around the cam and bearing, which are already
built in place (major axis along +y).

Transition: the deformed rim spans the face width only. The wall, diaphragm and hub above it
(z > face width) are drawn round, as manufactured; in the running gear the wall carries the
deformation from the rim into the round diaphragm (the coning the check's face-width sections
model), which this assembly does not draw.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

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
    from gearcad.solids.kernel import compound

    return compound(faces)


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


def round_body(dims):
    """The FS wall, diaphragm and hub above the rim (z = face width .. length), round as
    manufactured, with the bolt holes."""
    from gearcad.solids.parts import _fs_body_profile, bolt_centers

    f = dims.flexspline
    with K.kernel_step("meshing assembly: flexspline body"):
        body = K.single_solid(K.revolve(K.xz_profile_face(_fs_body_profile(f))),
                              "flexspline body")
        if f.bolt_count:
            tools = K.cylinders(bolt_centers(f.bolt_count, f.bolt_circle_diameter),
                                f.bolt_hole_diameter / 2, f.length - f.hub_thickness - 1.0,
                                f.hub_thickness + 2.0)
            body = K.single_solid(K.cut(body, tools), "flexspline body")
    K.check_valid(body, "flexspline body")
    return body


@dataclass(frozen=True)
class MeshingAssembly:
    """The parts as they run at WG angle 0 (OCCT shapes and build123d objects)."""

    rim: object                  # deformed toothed rim, TopoDS_Solid
    rim_volume: float            # mm^3
    body: object                 # round wall, diaphragm and hub above the rim
    circular_spline: object      # build123d part
    wave_generator: object       # build123d Compound of cam (and bearing ring)
    compound: object             # build123d Compound with names and colours

    TRANSITION = ("the toothed rim (z = 0 .. face width) is deformed as it runs; the wall, "
                  "diaphragm and hub above it are drawn round, as manufactured (the running "
                  "wall carries the deformation into the round diaphragm: coning, not drawn)")


def meshing_assembly(analysis, dims, parts) -> MeshingAssembly:
    """The meshing assembly from the built parts (``gearcad.solids.parts.build_parts``)."""
    from build123d import Compound, Solid

    from gearcad.solids.parts import COLORS

    rim, vol = deformed_rim(analysis, dims)
    body = round_body(dims)
    fs_rim = Solid(rim)
    fs_rim.label, fs_rim.color = "flexspline_rim_deformed", COLORS["flexspline"]
    fs_body = Solid(body)
    fs_body.label, fs_body.color = "flexspline_body_round", COLORS["flexspline"]
    fs = Compound(children=[fs_rim, fs_body], label="flexspline_running")
    fs.color = COLORS["flexspline"]
    # copies: a build123d object has one parent, and the parts stay in their own assembly
    cs = copy.copy(parts["circular_spline"])
    wg_in = parts["wave_generator"]
    wg = Compound(children=[copy.copy(k) for k in (wg_in.cam, getattr(wg_in, "bearing", None))
                            if k is not None], label="wave_generator")
    wg.color = COLORS["wave_generator"]
    comp = Compound(children=[fs, cs, wg], label="harmonic_drive_meshing")
    return MeshingAssembly(rim=rim, rim_volume=vol, body=body, circular_spline=cs,
                           wave_generator=wg, compound=comp)


GLB_TOLERANCE = 2e-3   # mm, chord error of the glTF meshes (a viewing file)


def write_meshing(asm: MeshingAssembly, out_dir) -> dict:
    """``assembly_meshing.step`` and ``assembly_meshing.glb`` into ``out_dir`` (each written
    atomically); returns {name: Path}."""
    from pathlib import Path

    from build123d import export_gltf

    from gearcad.files.outputs import atomic_path
    from gearcad.solids.export import export_step

    out_dir = Path(out_dir)
    step = export_step(asm.compound, out_dir / "assembly_meshing.step", pcurves=False)
    glb = out_dir / "assembly_meshing.glb"
    with atomic_path(glb) as tmp:
        tmp = Path(tmp)
        path = tmp.with_suffix(".glb") if tmp.suffix != ".glb" else tmp
        if not export_gltf(asm.compound, str(path), binary=True,
                           linear_deflection=GLB_TOLERANCE, angular_deflection=0.2):
            raise BuildError("assembly_meshing.glb: the glTF writer failed")
        if path != tmp:
            path.replace(tmp)
    return {"assembly_meshing.step": step, "assembly_meshing.glb": glb}
