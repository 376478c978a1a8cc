"""The thin layer between exact 2D outlines and the OCCT kernel (OCP).

Outlines become edges that share their vertices (consecutive pieces use the same
``TopoDS_Vertex``, so the wire is closed topologically, not by tolerance), then one wire, one
planar face with its holes, and one prism. Kernel exceptions become :class:`BuildError` with the
part and the key that decide the failing step.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np

from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
from OCP.BRepBuilderAPI import (BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace,
                                BRepBuilderAPI_MakeVertex, BRepBuilderAPI_MakeWire)
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakePrism, BRepPrimAPI_MakeRevol
from OCP.GC import GC_MakeArcOfCircle
from OCP.Geom import Geom_BSplineCurve, Geom_Circle
from OCP.GProp import GProp_GProps
from OCP.gp import gp_Ax1, gp_Ax2, gp_Circ, gp_Dir, gp_Pln, gp_Pnt, gp_Vec
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Shape
from OCP.BRep import BRep_Builder
try:  # OCP 8 names its collection classes after the element type
    from OCP.collections import Array1_double as RealArray
    from OCP.collections import Array1_gp_Pnt as PntArray
    from OCP.collections import Array1_int as IntArray
    from OCP.collections import (
        IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeOwners)
    from OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeIndex
    from OCP.collections import List_TopoDS_Shape as TopTools_ListOfShape
except ModuleNotFoundError:  # OCP 7.9 (the CadQuery 2.8 environment)
    from OCP.TColgp import TColgp_Array1OfPnt as PntArray
    from OCP.TColStd import TColStd_Array1OfInteger as IntArray
    from OCP.TColStd import TColStd_Array1OfReal as RealArray
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape as ShapeOwners
    from OCP.TopTools import TopTools_IndexedMapOfShape as ShapeIndex
    from OCP.TopTools import TopTools_ListOfShape

from gearcad.core.errors import BuildError
from gearcad.core.geometry2d import Arc, Line
from gearcad.solids.imports import pool_allowed
from gearcad.core.flank_spline import FlankSpline
from gearcad.solids.outline import Piece

_Z = gp_Dir(0, 0, 1)
_MZ = gp_Dir(0, 0, -1)


@contextmanager
def kernel_step(what: str):
    """Turn any kernel failure inside the block into a one-line BuildError naming ``what``."""
    try:
        yield
    except BuildError:
        raise
    except Exception as exc:  # OCP raises Standard_Failure subclasses as plain exceptions
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BuildError(f"{what}: the kernel failed ({msg})") from None


def _pnt(p, z: float = 0.0) -> gp_Pnt:
    return gp_Pnt(float(p[0]), float(p[1]), z)


def reverse_pieces(pieces: list[Piece]) -> list[Piece]:
    """The same outline traced the other way (joint flags move with it)."""
    n = len(pieces)
    out = []
    for i in range(n - 1, -1, -1):
        # the joint after the reversed piece i is the joint that was before piece i
        out.append(Piece(pieces[i].prim.reversed(), pieces[i - 1].smooth_after))
    return out


def edges_from_pieces_open(pieces: list[Piece], z: float = 0.0) -> list:
    return edges_from_pieces(pieces, z, closed=False)


def edges_from_pieces(pieces: list[Piece], z: float = 0.0, closed: bool = True) -> list:
    """One edge per piece; consecutive edges share a vertex; when closed, the last ends on the
    first's start vertex (the gaps were checked by :func:`outline.check_outline`)."""
    v0 = BRepBuilderAPI_MakeVertex(_pnt(pieces[0].prim.start, z)).Vertex()
    v = v0
    edges = []
    n = len(pieces)
    for i, pc in enumerate(pieces):
        p = pc.prim
        v_end = v0 if (closed and i == n - 1) else BRepBuilderAPI_MakeVertex(_pnt(p.end, z)).Vertex()
        if isinstance(p, Line):
            mk = BRepBuilderAPI_MakeEdge(v, v_end)
        elif isinstance(p, Arc):
            ax = gp_Ax2(_pnt(p.center, z), _Z if p.sweep >= 0 else _MZ)
            mk = BRepBuilderAPI_MakeEdge(Geom_Circle(ax, p.radius), v, v_end)
        elif isinstance(p, FlankSpline):
            mk = BRepBuilderAPI_MakeEdge(bspline_curve(p, z), v, v_end)
        else:  # pragma: no cover
            raise TypeError(type(p))
        if not mk.IsDone():
            raise BuildError(f"edge {i} ({p.kind}) could not be made (error {mk.Error()})")
        edges.append(mk.Edge())
        v = v_end
    return edges


def bspline_curve(sp: FlankSpline, z: float = 0.0):
    """The OCCT curve of a :class:`~gearcad.core.flank_spline.FlankSpline`: the same poles,
    knots and degree, in the plane z."""
    knots = np.asarray(sp.knots, float)
    brk, mult = np.unique(knots, return_counts=True)
    poles = PntArray(1, len(sp.poles))
    for j, q in enumerate(sp.poles):
        poles.SetValue(j + 1, _pnt(q, z))
    kn, mu = RealArray(1, len(brk)), IntArray(1, len(brk))
    for j, (b, m) in enumerate(zip(brk, mult)):
        kn.SetValue(j + 1, float(b))
        mu.SetValue(j + 1, int(m))
    return Geom_BSplineCurve(poles, kn, mu, sp.degree)


def wire_from_edges(edges):
    lst = TopTools_ListOfShape()
    for e in edges:
        lst.Append(e)
    mk = BRepBuilderAPI_MakeWire()
    mk.Add(lst)
    if not mk.IsDone():
        raise BuildError(f"the wire could not be closed (error {mk.Error()})")
    w = mk.Wire()
    return w


def outline_wire(pieces: list[Piece], z: float = 0.0):
    return wire_from_edges(edges_from_pieces(pieces, z))


def circle_wire(radius: float, center=(0.0, 0.0), ccw: bool = True, z: float = 0.0):
    e = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(_pnt(center, z), _Z if ccw else _MZ),
                                        radius)).Edge()
    return wire_from_edges([e])


def planar_face(outer, holes=(), z: float = 0.0):
    """Face in the plane z bounded by ``outer`` (counter-clockwise) with clockwise holes."""
    mk = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0, 0, z), _Z), outer, True)
    for h in holes:
        mk.Add(h)
    if not mk.IsDone():
        raise BuildError(f"the planar face could not be made (error {mk.Error()})")
    return mk.Face()


def prism(face, height: float, z0: float = 0.0):
    mk = BRepPrimAPI_MakePrism(face, gp_Vec(0, 0, height), True)
    mk.Build()
    if not mk.IsDone():
        raise BuildError("the extrusion failed")
    return mk.Shape()


def xz_profile_face(segments):
    """Face in the XZ half-plane (x = radius, z = axial) from a closed list of segments, each
    ``("line", p, q)`` or ``("arc", p, mid, q)`` with 2D points (r, z)."""
    def P(p):
        return gp_Pnt(float(p[0]), 0.0, float(p[1]))
    edges = []
    verts = {}

    def V(p):
        key = (round(p[0], 12), round(p[1], 12))
        if key not in verts:
            verts[key] = BRepBuilderAPI_MakeVertex(P(p)).Vertex()
        return verts[key]
    for s in segments:
        if s[0] == "line":
            edges.append(BRepBuilderAPI_MakeEdge(V(s[1]), V(s[2])).Edge())
        else:
            arc = GC_MakeArcOfCircle(P(s[1]), P(s[2]), P(s[3])).Value()
            edges.append(BRepBuilderAPI_MakeEdge(arc, V(s[1]), V(s[3])).Edge())
    w = wire_from_edges(edges)
    mk = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0, 0, 0), gp_Dir(0, -1, 0)), w, True)
    if not mk.IsDone():
        raise BuildError("the revolve profile face could not be made")
    return mk.Face()


def revolve(face):
    mk = BRepPrimAPI_MakeRevol(face, gp_Ax1(gp_Pnt(0, 0, 0), _Z), 2 * math.pi, True)
    mk.Build()
    if not mk.IsDone():
        raise BuildError("the revolution failed")
    return mk.Shape()


def compound(shapes) -> TopoDS_Compound:
    """One TopoDS compound of ``shapes`` (faces, solids, ...)."""
    comp = TopoDS_Compound()
    bld = BRep_Builder()
    bld.MakeCompound(comp)
    for s in shapes:
        bld.Add(comp, s)
    return comp


def cylinders(centers, radius: float, z0: float, height: float):
    """A compound of axial cylinders (tools for one boolean cut)."""
    return compound(BRepPrimAPI_MakeCylinder(gp_Ax2(_pnt(c, z0), _Z), radius, height).Shape()
                    for c in centers)


def _boolean(op, a, b, curved: bool, glue: bool, what: str):
    """Run the boolean ``op`` (a BRepAlgoAPI operation) of ``a`` with the tool ``b``.
    ``glue``: the two only touch on a shared plane. ``curved``: ``a`` has many B-spline faces
    (a lofted, modified rim): oriented bounding boxes and the thread pool (where allowed) cut
    the interference search (the modified reference's fuse 4.8 s -> 2.8 s); on planar
    extrusions both cost more than they save, and the pool stays off there."""
    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(a)
    tools.Append(b)
    op.SetArguments(args)
    op.SetTools(tools)
    if glue:
        from OCP.BOPAlgo import BOPAlgo_GlueEnum
        op.SetGlue(BOPAlgo_GlueEnum.BOPAlgo_GlueShift)
    if curved:
        from gearcad.solids.imports import pool_allowed

        op.SetUseOBB(True)
        op.SetRunParallel(pool_allowed())
    else:
        op.SetRunParallel(False)
    op.Build()
    if not op.IsDone():
        raise BuildError(f"the boolean {what} failed")
    return op.Shape()


def cut(shape, tool, curved: bool = False):
    """``shape`` less ``tool`` (``curved``: see :func:`_boolean`)."""
    if not curved:
        op = BRepAlgoAPI_Cut(shape, tool)
        if not op.IsDone():
            raise BuildError("the boolean cut failed")
        return op.Shape()
    return _boolean(BRepAlgoAPI_Cut(), shape, tool, True, False, "cut")


def fuse_touching(a, b, curved: bool = False):
    """Fuse two solids that only touch (a shared plane): the glue option skips the
    face-face intersection of the toothed outline (``curved``: see :func:`_boolean`)."""
    return _boolean(BRepAlgoAPI_Fuse(), a, b, curved, True, "fuse")


def single_solid(shape, what: str):
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    ex = TopExp_Explorer(shape, TopAbs_SOLID)
    solids = []
    while ex.More():
        solids.append(TopoDS.Solid(ex.Current()))
        ex.Next()
    if len(solids) != 1:
        raise BuildError(f"{what}: expected one solid, the kernel made {len(solids)}")
    return solids[0]


#: the tables of :func:`face_vertices` of the last shapes asked for: [(shape, table)]
_FACE_TABLES: list = []


def face_vertices(shape):
    """Every face of ``shape`` with the points of its vertices, in one table: (faces, points
    (n, 3) array, start) where the vertices of ``faces[k]`` are ``points[start[k]:start[k +
    1]]`` (a face without vertices has none). The filters that pick faces by where their
    vertices lie work on the whole table at once. The table of the same shape (the mesh check's
    window and the STL's tooth faces of one part) is made once."""
    for known, table in _FACE_TABLES:
        if known.IsEqual(shape):
            return table
    table = _face_table(shape)
    _FACE_TABLES.insert(0, (shape, table))
    del _FACE_TABLES[4:]
    return table


def _face_table(shape):
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer

    face_of, vertex_of, pnt = TopoDS.Face, TopoDS.Vertex, BRep_Tool.Pnt_s
    faces, xyz, start = [], [], [0]
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        f = face_of(ex.Current())
        ex.Next()
        vx = TopExp_Explorer(f, TopAbs_VERTEX)
        while vx.More():
            xyz.append(pnt(vertex_of(vx.Current())).Coord())
            vx.Next()
        faces.append(f)
        start.append(len(xyz))
    pts, start = np.array(xyz, float).reshape(-1, 3), np.array(start, dtype=np.intp)
    pts.setflags(write=False)       # shared by every caller of the same shape
    start.setflags(write=False)
    return faces, pts, start


def per_face(values, start, reduce):
    """``reduce`` (a ufunc: np.minimum, np.maximum) of ``values`` over each face's vertices in
    the table of :func:`face_vertices`; NaN for a face without vertices."""
    n = len(start) - 1
    out = np.full(n, np.nan)
    has = start[1:] > start[:-1]
    if has.any():
        out[has] = reduce.reduceat(values, start[:-1][has])
    return out


def normal_to_axis(face) -> bool:
    """Whether ``face`` is a plane normal to the gear axis (an end face, a cap)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane

    s = BRepAdaptor_Surface(face)
    return s.GetType() == GeomAbs_Plane and abs(s.Plane().Axis().Direction().Z()) > 0.5


def volume(shape: TopoDS_Shape) -> float:
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    return props.Mass()


def check_valid(shape, what: str):
    if not BRepCheck_Analyzer(shape, True, pool_allowed()).IsValid():
        raise BuildError(f"{what}: the solid fails the kernel's validity check (is_valid)")
    v = volume(shape)
    if not v > 0:
        raise BuildError(f"{what}: the solid has non-positive volume {v:.6g} mm^3 "
                         f"(inside-out outline)")
    return v


# ----------------------------------------------------------------------------------------------
# toothed prisms with their caps in sectors

#: teeth per cap sector. A planar face bounded by one wire of n edges costs a STEP reader (its
#: shape healing), the validity check and the mesher time that grows about as n^2 to n^3: a
#: closed cap of a 160-tooth outline (1,300 edges) takes seconds to read back, ten sectors of
#: 16 teeth a few hundredths. The split is topological only: the solid, its volume and its
#: lateral faces are unchanged.
TEETH_PER_SECTOR = 10


def _angle(p) -> float:
    return math.atan2(float(p[1]), float(p[0]))


def sector_splits(pieces: list[Piece], n_sectors: int, circle_radius: float,
                  holes=()) -> list[int]:
    """Indices of the pieces (of a counter-clockwise closed outline) at whose start vertex the
    caps are split by a radial line to the circle of ``circle_radius``: vertices on the
    outline's extreme radius nearest the circle (the FS roots, the CS tips), about evenly
    spaced in angle, with radial lines that clear every hole ((centre, radius) pairs)."""
    starts = np.array([pc.prim.start for pc in pieces], float)
    r = np.hypot(starts[:, 0], starts[:, 1])
    near = r.min() if circle_radius < r.mean() else r.max()
    cand = np.nonzero(np.abs(r - near) <= 1e-6 * max(1.0, near))[0]
    if len(cand) < n_sectors:
        raise BuildError(f"only {len(cand)} outline vertices to split the caps at")
    ang = np.arctan2(starts[cand, 1], starts[cand, 0])

    def clear(i) -> bool:
        p = starts[i]
        u = p / np.hypot(*p)
        a, b = sorted((circle_radius, float(np.hypot(*p))))
        for c, rh in holes:
            t = min(max(float(np.dot(c, u)), a), b)
            if np.hypot(*(np.asarray(c) - t * u)) <= rh * 1.05:
                return False
        return True

    out = []
    step = 2 * math.pi / n_sectors
    for k in range(n_sectors):
        target = ang[0] + k * step
        order = np.argsort(np.abs((ang - target + math.pi) % (2 * math.pi) - math.pi))
        i = next((int(cand[j]) for j in order if clear(int(cand[j]))), None)
        if i is None:
            raise BuildError("no radial line clears the holes to split the caps")
        out.append(i)
    out = sorted(set(out))
    if len(out) < 2:
        raise BuildError("the caps need at least two sectors")
    return out


def sector_faces(pieces: list[Piece], circle_radius: float, splits: list[int],
                 outline_outside: bool, holes=()) -> list:
    """The planar region between a closed counter-clockwise outline and a circle centred on the
    axis, as one face per sector between consecutive split vertices (see
    :func:`sector_splits`). The faces share their radial edges and the outline edges.
    ``outline_outside``: the outline bounds the region outside (FS: toothed rim around its
    bore), else inside (CS: tooth spaces inside the ring). ``holes``: (centre, radius) pairs,
    each a circular hole of the sector that contains its centre."""
    edges = edges_from_pieces(pieces)
    n = len(pieces)
    vtx = [TopoDS.Vertex(_first_vertex(e)) for e in edges]
    circ = Geom_Circle(gp_Ax2(gp_Pnt(0, 0, 0), _Z), circle_radius)
    cverts, radials = [], []
    for i in splits:
        a = _angle(pieces[i].prim.start)
        cv = BRepBuilderAPI_MakeVertex(gp_Pnt(circle_radius * math.cos(a),
                                              circle_radius * math.sin(a), 0.0)).Vertex()
        cverts.append((a, cv))
        radials.append(BRepBuilderAPI_MakeEdge(cv, vtx[i]).Edge())
    m = len(splits)
    faces = []
    for k in range(m):
        i0, i1 = splits[k], splits[(k + 1) % m]
        run = [edges[j % n] for j in range(i0, i1 if i1 > i0 else i1 + n)]
        a0, c0 = cverts[k]
        a1, c1 = cverts[(k + 1) % m]
        if a1 <= a0:
            a1 += 2 * math.pi
        arc = BRepBuilderAPI_MakeEdge(circ, c0, c1).Edge()
        r0, r1 = radials[k], radials[(k + 1) % m]
        if outline_outside:
            wire_edges = run + [r1.Reversed(), arc.Reversed(), r0]
        else:
            wire_edges = [arc, r1] + [e.Reversed() for e in reversed(run)] + [r0.Reversed()]
        wire = wire_from_edges(wire_edges)
        inner = []
        for c, rh in holes:
            ac = _angle(c)
            if (ac - a0) % (2 * math.pi) < (a1 - a0):
                inner.append(circle_wire(rh, c, ccw=False))
        faces.append(planar_face(wire, inner))
    return faces


def _first_vertex(edge):
    from OCP.TopExp import TopExp

    return TopExp.FirstVertex_s(TopoDS.Edge(edge), True)


def sector_prism(faces, height: float):
    """One solid: the sector faces (sharing their radial edges) extruded by ``height`` along z,
    without the inner walls that the shared radial edges would sweep."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS_Shell
    from OCP.TopExp import TopExp

    comp = TopoDS_Compound()
    bld = BRep_Builder()
    bld.MakeCompound(comp)
    for f in faces:
        bld.Add(comp, f)
    mk = BRepPrimAPI_MakePrism(comp, gp_Vec(0, 0, height), True)
    mk.Build()
    if not mk.IsDone():
        raise BuildError("the extrusion failed")
    swept = mk.Shape()
    owners = ShapeOwners()
    TopExp.MapShapesAndAncestors_s(swept, TopAbs_FACE, TopAbs_SOLID, owners)
    shell = TopoDS_Shell()
    bld.MakeShell(shell)
    sx = TopExp_Explorer(swept, TopAbs_SOLID)
    n_solids = 0
    while sx.More():
        n_solids += 1
        fx = TopExp_Explorer(sx.Current(), TopAbs_FACE)
        while fx.More():
            f = fx.Current()
            if owners.FindFromKey(f).Size() == 1:   # a wall between two sectors has two
                bld.Add(shell, f)
            fx.Next()
        sx.Next()
    if n_solids != len(faces):
        raise BuildError(f"the sector extrusion made {n_solids} solids from {len(faces)} faces")
    return _solid_of_shell(shell)


def closed_solid(faces):
    """One solid bounded by ``faces``, which share their edges and close (no sewing)."""
    from OCP.TopoDS import TopoDS_Shell

    shell = TopoDS_Shell()
    bld = BRep_Builder()
    bld.MakeShell(shell)
    for f in faces:
        bld.Add(shell, f)
    return _solid_of_shell(shell)


def _solid_of_shell(shell):
    from OCP.TopoDS import TopoDS_Solid

    shell.Closed(True)
    solid = TopoDS_Solid()
    bld = BRep_Builder()
    bld.MakeSolid(solid)
    bld.Add(solid, shell)
    return solid
