"""Direct strips for the straight-swept faces and grids for the tori of the STL tessellation.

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

A torus face bounded by the four sides of its parameter rectangle (the fillets of a revolved
body: the FS's wall into its diaphragm) is a grid in its two angles (:func:`torus_faces`): rows
of nodes on circles at uniform steps of the tube angle, each divided uniformly, with the two
sagittas held to half the tolerance each. The mesher's own tessellation of such a face is
about 1.4 times as many triangles, at many times the cost.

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


def _edge(emap, i: int):
    """Edge ``i`` of the edge map (:class:`gearcad.solids.kernel.ShapeIndex`)."""
    from OCP.TopoDS import TopoDS

    return TopoDS.Edge(emap.FindKey(i))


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
            arcs.append(emap.Add(e))
        elif t == GeomAbs_Line:
            lines.append(emap.Add(e))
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
            edge = _edge(emap, e)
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
    ns = _natural_normal(plan.face, _edge(emap, ea), 0.5 * (ta[ia] + ta[ia + 1]))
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
        e = _edge(emap, li)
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


def _triangulation(pts, tri, tol: float):
    """A ``Poly_Triangulation`` of the points (n, 3) and 0-based triangles (m, 3), its
    deflection ``tol``. The calls are mapped over the columns (no Python loop per node: this
    is most of the strips' time)."""
    from OCP.gp import gp_Pnt
    from OCP.Poly import Poly_Triangle, Poly_Triangulation

    n, m = len(pts), len(tri)
    t = Poly_Triangulation(n, m, False)
    x, y, z = pts.T.tolist()
    deque(map(t.SetNode, range(1, n + 1), map(gp_Pnt, x, y, z)), 0)
    a, b, c = (tri + 1).T.tolist()
    deque(map(t.SetTriangle, range(1, m + 1), map(Poly_Triangle, a, b, c)), 0)
    t.Deflection(tol)
    return t


def _polygon(idx, par, tol: float):
    """A ``Poly_PolygonOnTriangulation`` of 0-based node indices and their edge parameters."""
    from OCP.Poly import Poly_PolygonOnTriangulation

    k = range(1, len(idx) + 1)
    pol = Poly_PolygonOnTriangulation(len(idx), True)
    deque(map(pol.SetNode, k, (np.asarray(idx) + 1).tolist()), 0)
    deque(map(pol.SetParameter, k, np.asarray(par, float).tolist()), 0)
    pol.Deflection(tol)
    return pol


def _store(plan, emap, pts, tri, polys, tol):
    """Put the strip on the shape: the face's triangulation and the polygons of its edges."""
    from OCP.BRep import BRep_Builder
    from OCP.TopLoc import TopLoc_Location

    t = _triangulation(pts, tri, tol)
    bld = BRep_Builder()
    bld.UpdateFace(plan.face, t)
    loc = TopLoc_Location()
    for ei, (idx, par) in polys.items():
        bld.UpdateEdge(_edge(emap, ei), _polygon(idx, par, tol), t, loc)


def strip_faces(faces_tol, angular: float) -> set:
    """Triangulate the straight-swept arc faces among ``faces_tol`` ((face, chord tolerance)
    pairs) as strips, in place (module docstring). Returns the hashes of the faces done; the
    others are left untouched for the mesher."""
    faces_tol = list(faces_tol)
    if not faces_tol:
        return set()
    from gearcad.solids.kernel import ShapeIndex

    emap = ShapeIndex()        # edges by identity, whatever their orientation; from 1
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


# ----------------------------------------------------------------------------------------------
# tori: a grid in their two angles

def _torus_sides(face, u0, u1, v0, v1):
    """The face's edge occurrences by side of its parameter rectangle: {side: (edge,
    orientation, first, last)} with ``first``/``last`` the surface parameter (u on the sides
    v = v0 'bottom' and v = v1 'top', v on u = u0 'left' and u = u1 'right') at the edge's
    first and last parameter; None unless every occurrence's pcurve is a straight line along
    one whole side and each side has exactly one."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d
    from OCP.GeomAbs import GeomAbs_Line
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    eps = 1e-9
    sides = {}
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge(ex.Current())
        ex.Next()
        if BRep_Tool.Degenerated_s(e):
            return None
        c2 = BRepAdaptor_Curve2d(e, face)
        if c2.GetType() != GeomAbs_Line:
            return None
        a, b = c2.Value(c2.FirstParameter()), c2.Value(c2.LastParameter())
        (au, av), (bu, bv) = (a.X(), a.Y()), (b.X(), b.Y())
        if abs(av - bv) < eps and abs(av - v0) < eps:
            side, first, last, span = "bottom", au, bu, (u0, u1)
        elif abs(av - bv) < eps and abs(av - v1) < eps:
            side, first, last, span = "top", au, bu, (u0, u1)
        elif abs(au - bu) < eps and abs(au - u0) < eps:
            side, first, last, span = "left", av, bv, (v0, v1)
        elif abs(au - bu) < eps and abs(au - u1) < eps:
            side, first, last, span = "right", av, bv, (v0, v1)
        else:
            return None
        if side in sides or abs(min(first, last) - span[0]) > eps \
                or abs(max(first, last) - span[1]) > eps:
            return None
        sides[side] = (e, e.Orientation(), first, last)
    return sides if len(sides) == 4 else None


def _torus_grid(face, tol: float, angular: float):
    """Triangulation of a torus face bounded by the four sides of its parameter rectangle:
    (points, triangles 0-based, sides as :func:`_torus_sides`, node indices per side in
    increasing surface parameter, seam), or None for any other face.

    Rows at uniform v are circles divided uniformly in u: every node lies on the torus, and
    the triangles of a grid cell deviate from it by at most the sagitta of the cell's u chord
    on the largest circle plus that of its v chord on the tube circle (the normal curvature
    along any direction lies between the principal ones), each held to half the tolerance."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_Torus
    from OCP.TopExp import TopExp

    if not face.Location().IsIdentity():
        return None
    s = BRepAdaptor_Surface(face, False)
    if s.GetType() != GeomAbs_Torus:
        return None
    torus = s.Torus()
    big, small = torus.MajorRadius(), torus.MinorRadius()
    if not big > small > 0:
        return None
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    sides = _torus_sides(face, u0, u1, v0, v1)
    if sides is None:
        return None
    if sides["bottom"][0].IsSame(sides["top"][0]):
        return None            # closed in v too (a whole torus): left to the mesher
    seam = sides["left"][0].IsSame(sides["right"][0])
    if seam and abs(u1 - u0 - 2 * math.pi) > 1e-9:
        return None
    # the largest circle of the face: at v = 0 (mod 2 pi) where that lies on it
    k = math.ceil(v0 / (2 * math.pi) - 1e-12)
    cos_max = 1.0 if 2 * math.pi * k <= v1 + 1e-12 else max(math.cos(v0), math.cos(v1))
    nu = arc_segments(big + small * cos_max, u1 - u0, 0.5 * tol, angular)
    nv = arc_segments(small, v1 - v0, 0.5 * tol, angular)
    ax = torus.Position()
    o, xd, yd, zd = ax.Location(), ax.XDirection(), ax.YDirection(), ax.Direction()
    o = np.array([o.X(), o.Y(), o.Z()])
    xd, yd, zd = (np.array([d.X(), d.Y(), d.Z()]) for d in (xd, yd, zd))
    u = u0 + (u1 - u0) * np.arange(nu + 1) / nu
    v = v0 + (v1 - v0) * np.arange(nv + 1) / nv
    u[-1], v[-1] = u1, v1
    rho = big + small * np.cos(v)
    ring = np.cos(u)[:, None] * xd + np.sin(u)[:, None] * yd          # (nu+1, 3)
    pts = (o + rho[:, None, None] * ring[None] + (small * np.sin(v))[:, None, None] * zd)
    if seam:
        pts[:, -1] = pts[:, 0]
    # the corners are the vertices' points (the mesher's neighbours end their edges there)
    corner = {("bottom", 0): (0, 0), ("bottom", 1): (0, nu), ("top", 0): (nv, 0),
              ("top", 1): (nv, nu)}
    for side in ("bottom", "top"):
        e, _, first, last = sides[side]
        for end, vx in ((first, TopExp.FirstVertex_s(e)), (last, TopExp.LastVertex_s(e))):
            p = BRep_Tool.Pnt_s(vx)
            jj, kk = corner[(side, int(abs(end - u1) < abs(end - u0)))]
            pts[jj, kk] = (p.X(), p.Y(), p.Z())
            if seam:
                pts[jj, nu - kk] = (p.X(), p.Y(), p.Z())
    pts = pts.reshape(-1, 3)
    idx = np.arange((nv + 1) * (nu + 1)).reshape(nv + 1, nu + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # (u, v) counter-clockwise: the triangles follow the natural normal Su x Sv
    tri = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    nodes = {"bottom": idx[0], "top": idx[-1], "left": idx[:, 0], "right": idx[:, -1]}
    return pts, tri, sides, nodes, seam, (u, v)


def _side_polygon(side_info, nodes, grid_params):
    """(node indices, edge parameters) of one side's edge, in the order of its parameter."""
    from OCP.BRep import BRep_Tool

    e, _, first, last = side_info
    t0, t1 = BRep_Tool.Range_s(e)
    s = (grid_params - first) / (last - first)
    order = np.argsort(s, kind="stable")
    par = t0 + (t1 - t0) * s[order]
    par[0], par[-1] = t0, t1
    return nodes[order], par


def torus_faces(shape, tol: float, angular: float) -> set:
    """Triangulate, in place, the torus faces of ``shape`` bounded by the four sides of their
    parameter rectangle (the fillets of a revolved body) as grids in their two angles, with
    a chord tolerance ``tol`` (:func:`_torus_grid`); returns the hashes of the faces done. A
    torus is left to the mesher where a neighbouring face already has a triangulation or is
    another torus (its edge's nodes would have to agree with that face's). The faces left are
    meshed afterwards and take the shared edges' nodes from these polygons."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    from gearcad.solids.kernel import ShapeOwners

    grids = []
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        ex.Next()
        g = _torus_grid(f, tol, angular)
        if g is not None:
            grids.append((f, g))
    if not grids:
        return set()
    ancestors = ShapeOwners()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, ancestors)
    tori = [f for f, _ in grids]
    loc = TopLoc_Location()
    bld = BRep_Builder()
    done = set()
    for f, (pts, tri, sides, nodes, seam, (u, v)) in grids:
        lonely = True
        for e, *_ in sides.values():
            for other in ancestors.FindFromKey(e):
                if other.IsSame(f):
                    continue
                if any(other.IsSame(t) for t in tori) \
                        or BRep_Tool.Triangulation_s(TopoDS.Face(other), loc) is not None:
                    lonely = False
        if not lonely:
            continue
        t = _triangulation(pts, tri, tol)
        bld.UpdateFace(f, t)

        def polygon(side):
            return _polygon(*_side_polygon(sides[side], nodes[side],
                                           u if side in ("bottom", "top") else v), tol)

        for side in ("bottom", "top"):
            bld.UpdateEdge(sides[side][0], polygon(side), t, loc)
        if seam:
            # a closed edge: its polygon for the forward occurrence first
            left, right = polygon("left"), polygon("right")
            fwd, rev = (left, right) if sides["left"][1] != TopAbs_REVERSED else (right, left)
            bld.UpdateEdge(sides["left"][0], fwd, rev, t, loc)
        else:
            for side in ("left", "right"):
                bld.UpdateEdge(sides[side][0], polygon(side), t, loc)
        done.add(hash(f))
    return done
