"""The modified flexspline toothing as a solid (docs/theory.md, "Tooth modifications").

Each axial section's outline is built from its own exact profile (radial shift, thinning, tip
relief: :func:`gearcad.core.modification.section_profile`) as the plain one is
(:func:`gearcad.solids.outline.fs_outline`); the sections at the front end face,
at the nominal section and at the rear end face carry the same pieces in the same order. With a
radial-shift law every flank piece only translates along its tooth's axis from section to
section, and the rim is made of exact faces (:class:`RimFaces`: surfaces of linear extrusion,
planes and surfaces of revolution) that the cup body joins without a boolean
(:func:`joined_with_body`). A law that changes the flank arcs themselves (an axial thinning) is
lofted instead (OCCT ``ThruSections``, ruled). Without an axial law the one modified section is
extruded as the plain rim is.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np

from gearcad.core.geometry2d import Arc, Line
from gearcad.solids.outline import signed_area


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


def ccw(pieces, K):
    return pieces if signed_area(pieces) > 0 else K.reverse_pieces(pieces)


def tip_radius(profile, r_m: float) -> float:
    tc = profile.tip_corner if getattr(profile, "tip_corner", None) else profile.A
    return math.hypot(tc[0], tc[1] + r_m)


def root_radius(profile, r_m: float) -> float:
    return r_m + profile.tooth.ds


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


__all__ = ["lofted_rim", "section_positions", "tip_radius",
           "root_radius", "volume_integral", "Line", "np"]


# ----------------------------------------------------------------------------------------------
# the rim of exact analytic faces

TRANSLATION_TOL = 1e-10   # mm: how far a piece may be from its translate to count as translated
EDGE_TOL = 1e-7           # mm: tolerance of the edges and vertices (OCCT's Precision::Confusion)


def _spans(outlines):
    """For each span between consecutive sections and each piece: ("move", (dx, dy)) when the
    piece at the upper section is the one at the lower section translated by (dx, dy) (a
    surface of linear extrusion, a plane for a line; an arc's circle translates, its ends may
    slide along it), ("axis", None) for an arc centred on the
    gear axis (a surface of revolution), or None when any piece is neither (the rim is lofted
    instead)."""
    n = len(outlines[0])
    if any(len(o) != n for o in outlines):
        return None
    out = []
    for lo, hi in pairwise(outlines):
        row = []
        for a, b in zip(lo, hi):
            p, q = a.prim, b.prim
            if type(p) is not type(q) or not isinstance(p, (Arc, Line)):
                return None
            if isinstance(p, Arc) and math.hypot(*p.center) < TRANSLATION_TOL \
                    and math.hypot(*q.center) < TRANSLATION_TOL:
                if p.sweep <= 0 or q.sweep <= 0:      # the outline runs counter-clockwise
                    return None
                row.append(("axis", None))
                continue
            if isinstance(p, Arc):
                # the circle translates; an end may slide along it (the concave arc's end on
                # the root circle, whose radius follows the radial shift)
                t = np.subtract(q.center, p.center)
                ok = abs(q.radius - p.radius) < TRANSLATION_TOL
            else:
                t = np.subtract(q.start, p.start)
                ok = np.hypot(*(np.subtract(q.end, p.end) - t)) < TRANSLATION_TOL
            if not ok:
                return None
            row.append(("move", (float(t[0]), float(t[1]))))
        out.append(row)
    return out


def _cross(a, b) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same products in the same order (numpy's general
    version costs some 60 us a call, a noticeable share of a rim's faces)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _angle(p, c=(0.0, 0.0), sign: float = 1.0) -> float:
    """Parameter of ``p`` on a circle about ``c`` whose axis is +Z (``sign`` 1) or -Z (-1),
    with X as the reference direction."""
    return math.atan2(sign * (p[1] - c[1]), p[0] - c[0])


class RimFaces:
    """The toothed rim of a modified FS as exact faces that share their edges. Between two
    consecutive sections each piece of the outline that translates (the flank arcs and lines
    of a tooth, which move along the tooth's axis) sweeps a surface of linear extrusion along
    its translation (a plane for a line); an arc on the gear axis (the tip and root circles)
    sweeps the surface of revolution of the straight path of its first end, which passes
    through the path of its other end too (the mirror image of the first about the arc's
    bisector): at every height its section is the circle through the two ends, as the law's
    section is. The lateral edges are these straight paths. The end faces are planar: one face
    between the outline and a chord across every few teeth, and one face inside the chords
    around the circle that closes the part there (the bore, or the cup body's wall)."""

    def __init__(self, outlines: list, zs: list, spans: list):
        from OCP.BRep import BRep_Builder, BRep_Tool
        from OCP.BRepBuilderAPI import (
            BRepBuilderAPI_MakeEdge,
            BRepBuilderAPI_MakeVertex,
        )
        from OCP.Geom import (
            Geom_Circle,
            Geom_Line,
            Geom_Plane,
            Geom_SurfaceOfLinearExtrusion,
            Geom_SurfaceOfRevolution,
        )
        from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_Line
        from OCP.gp import gp_Ax1, gp_Ax2, gp_Ax3, gp_Dir, gp_Dir2d, gp_Pnt, gp_Pnt2d
        from OCP.TopoDS import TopoDS_Face, TopoDS_Wire

        from gearcad.solids.kernel import IntArray, RealArray
        try:
            from OCP.collections import Array1_gp_Pnt2d as Pnt2dArray
        except ModuleNotFoundError:  # OCP 7.9
            from OCP.TColgp import TColgp_Array1OfPnt2d as Pnt2dArray

        B = BRep_Builder()
        X, Z, MZ = gp_Dir(1, 0, 0), gp_Dir(0, 0, 1), gp_Dir(0, 0, -1)
        axis = gp_Ax1(gp_Pnt(0, 0, 0), Z)
        n, m = len(outlines[0]), len(zs)
        self.outlines, self.zs, self.n = outlines, zs, n

        def P(p, z):
            return gp_Pnt(float(p[0]), float(p[1]), float(z))

        V = [[BRepBuilderAPI_MakeVertex(P(pc.prim.start, z)).Vertex() for pc in o]
             for o, z in zip(outlines, zs)]
        # section edges; an arc's circle has X as its reference direction, so its parameter is
        # the angle about its centre (the kernel keeps the first one in [0, 2 pi))
        E = [[None] * n for _ in range(m)]
        curves = [[None] * n for _ in range(m)]
        rng = [[None] * n for _ in range(m)]
        for k, (o, z) in enumerate(zip(outlines, zs)):
            for j, pc in enumerate(o):
                p, v0, v1 = pc.prim, V[k][j], V[k][(j + 1) % n]
                if isinstance(p, Arc):
                    s = 1.0 if p.sweep >= 0 else -1.0
                    p1 = _angle(p.start, p.center, s) % (2 * math.pi)
                    c = Geom_Circle(gp_Ax2(P(p.center, z), Z if s > 0 else MZ, X), p.radius)
                    mk = BRepBuilderAPI_MakeEdge(c, v0, v1, p1, p1 + abs(p.sweep))
                else:
                    d = np.subtract(p.end, p.start)
                    c = Geom_Line(P(p.start, z), gp_Dir(float(d[0]), float(d[1]), 0.0))
                    mk = BRepBuilderAPI_MakeEdge(c, v0, v1, 0.0, float(np.hypot(*d)))
                if not mk.IsDone():
                    raise RuntimeError(f"section edge {j} at z = {z:g} (error {mk.Error()})")
                E[k][j], curves[k][j] = mk.Edge(), c
                if isinstance(p, Arc):
                    rng[k][j] = BRep_Tool.Range_s(E[k][j])
        # lateral edges: the straight path of each vertex from one section to the next
        Lat = [[None] * n for _ in range(m - 1)]
        lines = [[None] * n for _ in range(m - 1)]
        lat_len = [[0.0] * n for _ in range(m - 1)]
        for k in range(m - 1):
            for j in range(n):
                a, b = outlines[k][j].prim.start, outlines[k + 1][j].prim.start
                d = np.array([b[0] - a[0], b[1] - a[1], zs[k + 1] - zs[k]])
                L = float(np.linalg.norm(d))
                lines[k][j] = Geom_Line(P(a, zs[k]), gp_Dir(*map(float, d)))
                Lat[k][j] = BRepBuilderAPI_MakeEdge(lines[k][j], V[k][j], V[k + 1][j], 0.0,
                                                    L).Edge()
                lat_len[k][j] = L

        def turn(d):
            return 2 * math.pi * round(d / (2 * math.pi))

        def line2d(u, v, du, dv):
            return Geom2d_Line(gp_Pnt2d(u, v), gp_Dir2d(du, dv))

        def across(u0, u1, v1, length):
            """p-curve of a lateral edge (length ``length``) from (u0, 0) to (u1, v1) on a
            surface of linear extrusion: the line u = u0 where the end translates, else the
            straight segment in (u, v), parametrised as the edge is (its chord off the
            circle is rho du^2 / 8, below 1e-12 mm for a slide of a few nanometres)."""
            if abs(u1 - u0) < 1e-15:
                return line2d(u0, 0.0, 0.0, 1.0)
            poles = Pnt2dArray(1, 2)
            poles.SetValue(1, gp_Pnt2d(u0, 0.0))
            poles.SetValue(2, gp_Pnt2d(u1, v1))
            kn, mu = RealArray(1, 2), IntArray(1, 2)
            kn.SetValue(1, 0.0)
            kn.SetValue(2, length)
            mu.SetValue(1, 2)
            mu.SetValue(2, 2)
            return Geom2d_BSplineCurve(poles, kn, mu, 1)

        # the second path on a surface of revolution: (rotation, height) along the line is
        # not linear in its parameter, so its p-curve is the cubic through four of its points
        # (1e-15 rad from the path on the reference)
        bern = np.linalg.inv(np.array([[math.comb(3, i) * t ** i * (1 - t) ** (3 - i)
                                        for i in range(4)] for t in (0, 1 / 3, 2 / 3, 1)]))
        ts = np.array([0.0, 1 / 3, 2 / 3, 1.0])

        def on_revolution(k, jg, jq, u_start):
            """p-curve of the path of vertex ``jq`` on the surface swept by that of ``jg``."""
            g0, g1 = outlines[k][jg].prim.start, outlines[k + 1][jg].prim.start
            q0, q1 = outlines[k][jq].prim.start, outlines[k + 1][jq].prim.start
            g = np.arctan2(g0[1] + ts * (g1[1] - g0[1]), g0[0] + ts * (g1[0] - g0[0]))
            q = np.arctan2(q0[1] + ts * (q1[1] - q0[1]), q0[0] + ts * (q1[0] - q0[0]))
            u = q - g
            u = u_start + np.remainder(u - u[0] + math.pi, 2 * math.pi) - math.pi
            cu, cv = bern @ u, bern @ (ts * lat_len[k][jg])
            poles = Pnt2dArray(1, 4)
            for i in range(4):
                poles.SetValue(i + 1, gp_Pnt2d(float(cu[i]), float(cv[i])))
            kn, mu = RealArray(1, 2), IntArray(1, 2)
            kn.SetValue(1, 0.0)
            kn.SetValue(2, lat_len[k][jq])
            mu.SetValue(1, 4)
            mu.SetValue(2, 4)
            return Geom2d_BSplineCurve(poles, kn, mu, 3)

        faces = []
        for k in range(m - 1):
            dz = zs[k + 1] - zs[k]
            for j in range(n):
                kind, t = spans[k][j]
                p = outlines[k][j].prim
                jn = (j + 1) % n
                e_bot, e_top, e_l, e_r = E[k][j], E[k + 1][j], Lat[k][j], Lat[k][jn]
                if kind == "move":
                    D = np.array([t[0], t[1], dz])
                    Dl = float(np.linalg.norm(D))
                    Dh = D / Dl
                    if isinstance(p, Arc):
                        # u: the circle's parameter, v: the distance along the translation;
                        # an end that slides along the circle has its path across u
                        surf = Geom_SurfaceOfLinearExtrusion(curves[k][j],
                                                             gp_Dir(*map(float, Dh)))
                        (p1, p2), sh = rng[k][j], turn(rng[k][j][0] - rng[k + 1][j][0])
                        q1, q2 = (u + sh for u in rng[k + 1][j])
                        pc = [(e_bot, line2d(0.0, 0.0, 1.0, 0.0)),
                              (e_top, line2d(sh, Dl, 1.0, 0.0)),
                              (e_l, across(p1, q1, Dl, lat_len[k][j])),
                              (e_r, across(p2, q2, Dl, lat_len[k][jn]))]
                    else:
                        # u along the line, v across it in the plane; normal T x D outward
                        T = np.array([*np.subtract(p.end, p.start), 0.0])
                        Lp = float(np.linalg.norm(T))
                        T /= Lp
                        N = _cross(T, Dh)
                        N /= np.linalg.norm(N)
                        Y = _cross(N, T)
                        surf = Geom_Plane(gp_Ax3(P(p.start, zs[k]), gp_Dir(*map(float, N)),
                                                 gp_Dir(*map(float, T))))
                        q = outlines[k + 1][j].prim.start
                        o = np.array([q[0] - p.start[0], q[1] - p.start[1], dz])
                        du, dv = float(Dh @ T), float(Dh @ Y)
                        pc = [(e_bot, line2d(0.0, 0.0, 1.0, 0.0)),
                              (e_top, line2d(float(o @ T), float(o @ Y), 1.0, 0.0)),
                              (e_l, line2d(0.0, 0.0, du, dv)),
                              (e_r, line2d(Lp, 0.0, du, dv))]
                else:
                    # u: the rotation from the first end's path, v: the distance along it
                    surf = Geom_SurfaceOfRevolution(lines[k][j], axis)
                    (a0, b0), (a1, _) = rng[k][j], rng[k + 1][j]
                    pc = [(e_bot, line2d(-a0, 0.0, 1.0, 0.0)),
                          (e_top, line2d(-a1, lat_len[k][j], 1.0, 0.0)),
                          (e_l, line2d(0.0, 0.0, 0.0, 1.0)),
                          (e_r, on_revolution(k, j, jn, b0 - a0))]
                f = TopoDS_Face()
                B.MakeFace(f, surf, EDGE_TOL)
                w = TopoDS_Wire()
                B.MakeWire(w)
                for e in (e_bot, e_r, e_top.Reversed(), e_l.Reversed()):
                    B.Add(w, e)
                w.Closed(True)
                B.Add(f, w)
                for e, c2 in pc:
                    B.UpdateEdge(e, c2, f, EDGE_TOL)
                faces.append(f)
        self.lateral = faces
        self.E = E
        self.V = V
        self._caps = {}

    # -- end faces ------------------------------------------------------------------------

    def chord_splits(self, k: int, r_inner: float) -> list[int]:
        """Vertex indices of section ``k`` joined by the chords: starts of root arcs (the
        outline's arcs on the axis at its smallest radius), every few teeth, each chord
        clear of the circle ``r_inner`` by a third of the rim between them."""
        o = self.outlines[k]
        roots = [j for j, pc in enumerate(o) if isinstance(pc.prim, Arc)
                 and math.hypot(*pc.prim.center) < TRANSLATION_TOL]
        r_min = min(o[j].prim.radius for j in roots)
        roots = [j for j in roots if abs(o[j].prim.radius - r_min) < 1e-9]
        z = len(roots)
        limit = r_inner + (r_min - r_inner) / 3
        per = 1
        while per < TEETH_PER_CHORD and r_min * math.cos((per + 1) * math.pi / z) > limit:
            per += 1
        if r_min * math.cos(per * math.pi / z) <= limit:
            raise RuntimeError("the rim is too thin for a chord between two tooth roots")
        count = max(3, math.ceil(z / per))
        return [roots[round(i * z / count)] for i in range(count)]

    def cap(self, k: int, r_inner: float):
        """The end face of section ``k`` less its inner disc: (faces between the outline and
        the chords, oriented as for the end z = zs[-1] (normal +z), the chord edges in
        counter-clockwise order); cached per section and circle."""
        if (k, r_inner) in self._caps:
            return self._caps[k, r_inner]
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

        from gearcad.solids.kernel import planar_face, wire_from_edges

        splits = self.chord_splits(k, r_inner)
        V, E, n, z = self.V[k], self.E[k], self.n, self.zs[k]
        chords = [BRepBuilderAPI_MakeEdge(V[a], V[b]).Edge()
                  for a, b in zip(splits, splits[1:] + splits[:1])]
        faces = []
        for i, (a, b) in enumerate(zip(splits, splits[1:] + splits[:1])):
            run = [E[j % n] for j in range(a, b if b > a else b + n)]
            faces.append(planar_face(wire_from_edges(run + [chords[i].Reversed()]), z=z))
        self._caps[k, r_inner] = (faces, chords)
        return self._caps[k, r_inner]

    def end_faces(self, k: int, circle_edge, r_inner: float, top: bool,
                  r_clear: float | None = None) -> list:
        """The end face of section ``k`` closed by ``circle_edge`` (a full circle of radius
        ``r_inner`` about the axis in that plane): the chord faces and the face between the
        chords and the circle, with the outward normal (+z at the top end, -z at the
        bottom); the chords clear the circle ``r_clear`` (default ``r_inner``)."""
        from gearcad.solids.kernel import planar_face, wire_from_edges

        segs, chords = self.cap(k, r_inner if r_clear is None else max(r_clear, r_inner))
        hole = circle_edge if _turns_ccw(circle_edge) < 0 else circle_edge.Reversed()
        inner = planar_face(wire_from_edges(chords), [wire_from_edges([hole])], z=self.zs[k])
        faces = segs + [inner]
        return faces if top else [f.Reversed() for f in faces]


#: teeth between the two ends of a chord of an end face (fewer where the rim is thin)
TEETH_PER_CHORD = 10


def _turns_ccw(edge) -> float:
    """+1 if the (oriented) circle edge turns counter-clockwise about +z, -1 if clockwise."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.gp import gp_Pnt, gp_Vec
    from OCP.TopAbs import TopAbs_REVERSED

    c = BRepAdaptor_Curve(edge)
    p, v = gp_Pnt(), gp_Vec()
    c.D1(0.5 * (c.FirstParameter() + c.LastParameter()), p, v)
    s = p.X() * v.Y() - p.Y() * v.X()
    if edge.Orientation() == TopAbs_REVERSED:
        s = -s
    return 1.0 if s > 0 else -1.0


def _bore_face(circle_edge, height: float):
    """The cylinder face swept by the full circle ``circle_edge`` along z by ``height``, facing
    the axis; returns (face, the swept circle at the far end)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    mk = BRepPrimAPI_MakePrism(circle_edge, gp_Vec(0, 0, height), False)
    mk.Build()
    ex = TopExp_Explorer(mk.Shape(), TopAbs_FACE)
    face = TopoDS.Face(ex.Current())
    far = TopoDS.Edge(mk.LastShape())
    return (face if _faces_axis(face) else TopoDS.Face(face.Reversed())), far


def _faces_axis(face) -> bool:
    """Whether the outward normal of a cylinder face about the z axis points to the axis."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.TopAbs import TopAbs_REVERSED

    s = BRepAdaptor_Surface(face)
    u, v = 0.5 * (s.FirstUParameter() + s.LastUParameter()), 0.5 * (
        s.FirstVParameter() + s.LastVParameter())
    pr = BRepLProp_SLProps(s, u, v, 1, 1e-9)
    nrm, p = pr.Normal(), pr.Value()
    d = nrm.X() * p.X() + nrm.Y() * p.Y()
    if face.Orientation() == TopAbs_REVERSED:
        d = -d
    return d < 0




def analytic_rim(outlines: list, zs: list, r_bore: float, r_wall: float | None = None):
    """The rim solid of exact faces (:class:`RimFaces`) with its bore, or None when some
    piece neither translates nor lies on the gear axis between two sections (a law that thins
    the tooth along the face: the rim is lofted then). The chords of the rear end face clear
    the circle ``r_wall`` as well (the body's wall meets the rim there, see
    :func:`joined_with_body`, which reuses them). Returns (solid, faces)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.gp import gp_Ax2, gp_Circ, gp_Dir, gp_Pnt

    spans = _spans(outlines)
    if spans is None:
        return None
    rf = RimFaces(outlines, zs, spans)
    bottom = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(gp_Pnt(0, 0, zs[0]), gp_Dir(0, 0, 1)),
                                             r_bore)).Edge()
    bore, top = _bore_face(bottom, zs[-1] - zs[0])
    faces = (rf.lateral + rf.end_faces(0, bottom, r_bore, top=False)
             + rf.end_faces(len(zs) - 1, top, r_bore, top=True, r_clear=r_wall) + [bore])
    from gearcad.solids.kernel import closed_solid

    return closed_solid(faces), rf


def joined_with_body(rf: RimFaces, body, r_bore: float, r_wall: float):
    """The flexspline as one solid without a boolean: the rim's faces and the cup (or hat)
    body's faces but its planar end face at the rim's rear end z = b, which would be inside the
    part; the rim's rear end face there runs from the wall's outer circle to the teeth, and the
    bore continues the body's bore down to the front end face (both share the body's circle
    edges at z = b)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Plane
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    b = rf.zs[-1]
    keep, end = [], None
    ex = TopExp_Explorer(body, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        s = BRepAdaptor_Surface(f)
        if s.GetType() == GeomAbs_Plane and abs(s.Plane().Location().Z() - b) < 1e-9 \
                and abs(abs(s.Plane().Axis().Direction().Z()) - 1) < 1e-12:
            if end is not None:
                raise RuntimeError("the body has two end faces at the rim's rear end")
            end = f
        else:
            keep.append(f)
        ex.Next()
    if end is None:
        raise RuntimeError("the body has no end face at the rim's rear end")
    circles = {}
    ex = TopExp_Explorer(end, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge(ex.Current())
        c = BRepAdaptor_Curve(e)
        if c.GetType() == GeomAbs_Circle:
            circles[round(c.Circle().Radius(), 9)] = e
        ex.Next()
    inner, outer = circles.get(round(r_bore, 9)), circles.get(round(r_wall, 9))
    if inner is None or outer is None or len(circles) != 2:
        raise RuntimeError("the body's end face at the rim is not the ring bore .. wall")
    bore, front = _bore_face(inner, rf.zs[0] - b)
    faces = (rf.lateral + rf.end_faces(0, front, r_bore, top=False)
             + rf.end_faces(len(rf.zs) - 1, outer, r_wall, top=True) + [bore] + keep)
    from gearcad.solids.kernel import closed_solid

    return closed_solid(faces)
