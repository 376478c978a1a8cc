"""Direct strips for the straight-swept faces of the STL tessellation.

A face swept by a straight line along a circular arc (a cylinder face bounded by two arcs and
two straight edges, as the CS flanks, tip and root are, or a surface of linear extrusion of an
arc, as the modified FS flanks are, whose sweep direction is slanted) is triangulated here
without the mesher: each of its two arc edges is divided uniformly in angle so that the chord
error is at most the face's tolerance (and the angle per segment at most the angular
tolerance), and the face is the strip of triangles between the two node rows. The two arcs of
such a face are translates of each other along the sweep direction, so every triangle spans
one chord of one arc and a node of the other at the same position along the arc: it lies on
the face to that chord's error. The straight edges keep their two end vertices.

The nodes of an edge are computed once and shared by every strip face that bounds it, the
end nodes are the edge's vertices; the strips are stored on the shape (face triangulation and
polygons on it) before the mesher runs on the remaining faces, which then take the edges'
nodes as they are. The mesh stays watertight.

A face of any other kind, or one whose boundary is not two arcs and two straight edges, is left
to the mesher (:func:`gearcad.solids.export.mesh`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


def arc_segments(radius: float, span: float, tol: float, angular: float) -> int:
    """Number of equal segments of an arc of ``radius`` and angular ``span`` with a chord error
    at most ``tol`` and at most ``angular`` radians per segment."""
    step = angular
    if tol < radius:
        step = min(step, 2.0 * math.acos(1.0 - tol / radius))
    return max(1, math.ceil(abs(span) / step - 1e-9))


class _EdgeMap:
    """Edges by identity (the same edge whatever its orientation), numbered from 0."""

    def __init__(self):
        self._by_hash: dict[int, list[int]] = {}
        self._edges: list = []

    def FindIndex(self, edge) -> int:             # noqa: N802 (OCCT's name)
        bucket = self._by_hash.setdefault(hash(edge), [])
        for i in bucket:
            if self._edges[i].IsSame(edge):
                return i
        self._edges.append(edge)
        bucket.append(len(self._edges) - 1)
        return len(self._edges) - 1

    def FindKey(self, i: int):                    # noqa: N802
        return self._edges[i]


class _Plan:
    """One strip face: its two arc edges (indices into the edge map) and two straight edges."""

    __slots__ = ("face", "arcs", "lines", "sweep", "tol")

    def __init__(self, face, arcs, lines, sweep, tol):
        self.face, self.arcs, self.lines, self.sweep, self.tol = face, arcs, lines, sweep, tol


def _sweep_direction(face):
    """Unit sweep direction of a cylinder or of a surface of linear extrusion of a circle, in
    the model frame, or None for any other surface."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Cylinder, GeomAbs_SurfaceOfExtrusion

    s = BRepAdaptor_Surface(face, False)
    t = s.GetType()
    if t == GeomAbs_Cylinder:
        d = s.Cylinder().Axis().Direction()
    elif t == GeomAbs_SurfaceOfExtrusion and s.BasisCurve().GetType() == GeomAbs_Circle:
        d = s.Direction()
    else:
        return None
    return (d.X(), d.Y(), d.Z())


def _plan(face, emap, tol):
    """The strip plan of ``face``, or None where the face is not two arcs and two straight
    edges on a straight-swept circular surface."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Line
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    if not face.Location().IsIdentity():
        return None
    sweep = _sweep_direction(face)
    if sweep is None:
        return None
    arcs, lines = [], []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge(ex.Current())
        ex.Next()
        if BRep_Tool.IsClosed_s(e, face) or BRep_Tool.Degenerated_s(e):
            return None
        t = BRepAdaptor_Curve(e).GetType()
        if t == GeomAbs_Circle:
            arcs.append(emap.FindIndex(e))
        elif t == GeomAbs_Line:
            lines.append(emap.FindIndex(e))
        else:
            return None
    if len(arcs) != 2 or len(lines) != 2 or len(set(arcs + lines)) != 4:
        return None
    return _Plan(face, arcs, lines, sweep, tol)


class _Arcs:
    """The nodes of the strip faces' arc edges, computed for all of them at once: per edge its
    circle (centre, axes, radius), parameters and points (first and last = the vertices'
    points), and its two vertices."""

    def __init__(self, emap, edge_tol: dict, angular: float):
        from OCP.BRep import BRep_Tool
        from OCP.BRepAdaptor import BRepAdaptor_Curve
        from OCP.TopExp import TopExp

        keys = list(edge_tol)
        rows, ends, self.vertices = [], [], {}
        for e in keys:
            edge = emap.FindKey(e)
            c = BRepAdaptor_Curve(edge)
            circ = c.Circle()
            o, x, y = circ.Location(), circ.XAxis().Direction(), circ.YAxis().Direction()
            t0, t1 = c.FirstParameter(), c.LastParameter()
            r = circ.Radius()
            v0, v1 = TopExp.FirstVertex_s(edge), TopExp.LastVertex_s(edge)
            p0, p1 = BRep_Tool.Pnt_s(v0), BRep_Tool.Pnt_s(v1)
            rows.append((o.X(), o.Y(), o.Z(), x.X(), x.Y(), x.Z(), y.X(), y.Y(), y.Z(), r, t0,
                         t1, arc_segments(r, t1 - t0, edge_tol[e], angular)))
            ends.append((p0.X(), p0.Y(), p0.Z(), p1.X(), p1.Y(), p1.Z()))
            self.vertices[e] = (v0, v1)
        g = np.array(rows, float).reshape(-1, 13)
        n = g[:, 12].astype(int)
        start = np.concatenate([[0], np.cumsum(n + 1)])
        edge = np.repeat(np.arange(len(keys)), n + 1)
        k = np.arange(start[-1]) - start[edge]
        t = g[edge, 10] + (g[edge, 11] - g[edge, 10]) * (k / n[edge])
        last = start[1:] - 1
        t[last] = g[:, 11]
        rc, rs = g[edge, 9] * np.cos(t), g[edge, 9] * np.sin(t)
        pts = g[edge, 0:3] + rc[:, None] * g[edge, 3:6] + rs[:, None] * g[edge, 6:9]
        e6 = np.array(ends, float).reshape(-1, 6)
        pts[start[:-1]] = e6[:, 0:3]
        pts[last] = e6[:, 3:6]
        self.geom = dict(zip(keys, g.tolist()))
        self.params = {e: t[start[i]:start[i + 1]] for i, e in enumerate(keys)}
        self.points = {e: pts[start[i]:start[i + 1]] for i, e in enumerate(keys)}


def _natural_normal(face, edge, param):
    """Su x Sv of the face's surface at the point of ``edge`` at ``param``."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d, BRepAdaptor_Surface
    from OCP.gp import gp_Pnt, gp_Vec

    uv = BRepAdaptor_Curve2d(edge, face).Value(param)
    p, su, sv = gp_Pnt(), gp_Vec(), gp_Vec()
    BRepAdaptor_Surface(face, False).D1(uv.X(), uv.Y(), p, su, sv)
    n = su.Crossed(sv)
    return (n.X(), n.Y(), n.Z())


def _cross(u, v):
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _dot(u, v) -> float:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _strip(plan, emap, arcs: _Arcs):
    """Triangulation of one strip face: (points, triangles 0-based, {edge: (node indices,
    parameters)}), or None where its two arcs are not translates of each other along the
    sweep (to the face's tolerance)."""
    from OCP.BRep import BRep_Tool
    from OCP.TopExp import TopExp

    ea, eb = plan.arcs
    ga, gb = arcs.geom[ea], arcs.geom[eb]
    pa, pb = arcs.points[ea], arcs.points[eb]
    d = plan.sweep
    xa, ya = ga[3:6], ga[6:9]
    za, zb = _cross(ga[3:6], ga[6:9]), _cross(gb[3:6], gb[6:9])
    if abs(ga[9] - gb[9]) > 1e-9 * ga[9] or abs(abs(_dot(za, zb)) - 1) > 1e-9 \
            or abs(_dot(za, d)) < 0.5:
        return None
    # the angles of both rows in the frame of arc a (row a: its parameters)
    ta = arcs.params[ea]
    v = pb - gb[0:3]
    tb = np.arctan2(v @ ya, v @ xa)
    mid = 0.5 * (ta[0] + ta[-1])
    tb += 2 * np.pi * np.round((mid - tb) / (2 * np.pi))
    if ta[-1] < ta[0]:
        return None
    rev = tb[-1] < tb[0]
    ib = np.arange(len(pb))[::-1] if rev else np.arange(len(pb))
    qb, tb = pb[ib], tb[ib]
    if not (np.all(np.diff(tb) > 0)):
        return None
    # the straight edges join the rows' ends along the sweep, to the face's tolerance
    ends = (qb[[0, -1]] - pa[[0, -1]]).tolist()
    if max(math.sqrt(_dot(c, c)) for c in (_cross(u, d) for u in ends)) > plan.tol:
        return None
    na, nb = len(pa) - 1, len(pb) - 1
    # walk along the arcs: each step takes the next node of one row (row a first on a tie)
    order = np.argsort(np.concatenate([ta[1:], tb[1:]]), kind="stable")
    step_a = order < na
    i = np.cumsum(step_a) - step_a                    # row a nodes before each step
    j = np.cumsum(~step_a) - ~step_a
    # points: row a 0..na, row b in the aligned order na+1..na+nb+1
    tri = np.where(step_a[:, None],
                   np.column_stack([i, i + 1, na + 1 + j]),
                   np.column_stack([i, na + 2 + j, na + 1 + j]))
    pts = np.vstack([pa, qb])
    # orientation: the triangles follow the surface's natural normal (the writer turns them
    # over on a reversed face)
    k = int(np.argmax(step_a))
    p0, p1, p2 = pts[tri[k]].tolist()
    nt = _cross([p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]],
                [p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]])
    ia = int(tri[k][0])
    ns = _natural_normal(plan.face, emap.FindKey(ea), 0.5 * (ta[ia] + ta[ia + 1]))
    if _dot(nt, ns) < 0:
        tri = tri[:, [0, 2, 1]]
    # polygons on the triangulation: every edge's nodes in the order of its parameter
    pos_b = np.empty(nb + 1, dtype=int)
    pos_b[ib] = na + 1 + np.arange(nb + 1)
    pos_a = np.arange(na + 1)
    polys = {ea: (pos_a, ta), eb: (pos_b, arcs.params[eb])}
    corners = []
    for e, idx in ((ea, pos_a), (eb, pos_b)):
        v0, v1 = arcs.vertices[e]
        corners += [(v0, int(idx[0])), (v1, int(idx[-1]))]
    for li in plan.lines:
        e = emap.FindKey(li)
        ends = []
        for v in (TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)):
            hit = [k for w, k in corners if w.IsSame(v)]
            if len(hit) != 1:
                return None
            ends.append(hit[0])
        if ends[0] == ends[1]:
            return None
        polys[li] = (np.array(ends), np.array(BRep_Tool.Range_s(e), float))
    return pts, tri, polys


def _store(plan, emap, pts, tri, polys, tol):
    """Put the strip on the shape: the face's triangulation and the polygons of its edges."""
    from OCP.BRep import BRep_Builder
    from OCP.gp import gp_Pnt
    from OCP.Poly import Poly_PolygonOnTriangulation, Poly_Triangle, Poly_Triangulation
    from OCP.TopLoc import TopLoc_Location

    # the calls are mapped over the columns (no Python loop per node: this is most of the
    # strips' time)
    n, m = len(pts), len(tri)
    t = Poly_Triangulation(n, m, False)
    x, y, z = pts.T.tolist()
    deque(map(t.SetNode, range(1, n + 1), map(gp_Pnt, x, y, z)), 0)
    a, b, c = (tri + 1).T.tolist()
    deque(map(t.SetTriangle, range(1, m + 1), map(Poly_Triangle, a, b, c)), 0)
    t.Deflection(tol)
    bld = BRep_Builder()
    bld.UpdateFace(plan.face, t)
    loc = TopLoc_Location()
    for ei, (idx, par) in polys.items():
        k = range(1, len(idx) + 1)
        pol = Poly_PolygonOnTriangulation(len(idx), True)
        deque(map(pol.SetNode, k, (idx + 1).tolist()), 0)
        deque(map(pol.SetParameter, k, par.tolist()), 0)
        pol.Deflection(tol)
        bld.UpdateEdge(emap.FindKey(ei), pol, t, loc)


def strip_faces(faces_tol, angular: float) -> set:
    """Triangulate the straight-swept arc faces among ``faces_tol`` ((face, chord tolerance)
    pairs) as strips, in place (module docstring). Returns the hashes of the faces done; the
    others are left untouched for the mesher."""
    faces_tol = list(faces_tol)
    if not faces_tol:
        return set()
    emap = _EdgeMap()
    plans = [p for p in (_plan(f, emap, tol) for f, tol in faces_tol) if p is not None]
    # an edge's tolerance: the finest of its strip faces'
    edge_tol: dict[int, float] = {}
    for p in plans:
        for e in p.arcs:
            edge_tol[e] = min(edge_tol.get(e, math.inf), p.tol)
    arcs = _Arcs(emap, edge_tol, angular)
    strips = [(p, _strip(p, emap, arcs)) for p in plans]
    # a face left to the mesher takes the nodes of an edge it shares with a strip from the
    # strip's polygon
    done = set()
    for p, s in strips:
        if s is not None:
            _store(p, emap, *s, p.tol)
            done.add(hash(p.face))
    return done
