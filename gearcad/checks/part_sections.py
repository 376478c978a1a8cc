"""Axial sections of a toothed solid where the teeth meet, from its own B-rep
(docs/theory.md section 6, "Mesh check of the built parts").

The faces of the solid that bound its teeth inside an angular window about the +y axis (FS
tooth 0, or CS spaces -1 .. 1) and a radial band are copied (the part's own faces keep no
triangulation of ours) and tessellated by OCCT's BRepMesh with a small absolute linear
deflection; the triangles are cut by the planes ``z = const`` of the axial sections and the
cuts are chained into one open polyline per section, ordered with the material on its left
(FS: from the +x end to the -x end, material below; CS: from -x to +x, material above). The
triangulation of each face lies within its stated deflection of the face (OCCT's
``Poly_Triangulation::Deflection``), so each section polyline lies within the largest
deflection of the faces it cuts of the part's true section.

Nothing here knows how the part was made: a solid built by :mod:`gearcad.solids` and one read
from a STEP file go through the same code. The OCP imports are local to the functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.errors import BuildError

#: mm: default linear deflection of the tooth faces (half the mesh check's 0.1 um band each)
DEFLECTION = 4e-5
#: rad: angular deflection (the linear one governs on every tooth arc)
ANGULAR = 0.02
#: mm: sections at the end planes are cut this far inside the face width (exactly at an end
#: plane every node of the lateral faces lies in the cutting plane)
END_INSET = 1e-4


@dataclass(frozen=True)
class LocalMesh:
    """The tessellated faces of one part near the +y axis."""

    nodes: np.ndarray          # (N, 3) mm
    triangles: np.ndarray      # (T, 3) node indices
    deflection: float          # largest deflection of the triangulation, mm
    z_range: tuple[float, float]
    n_faces: int

    def arrays(self) -> dict:
        """The mesh as plain arrays (:meth:`from_arrays` gives it back): what the solids
        worker hands to the mesh check in an ``.npz`` file."""
        return {"nodes": self.nodes, "triangles": self.triangles,
                "scalars": np.array([self.deflection, *self.z_range, self.n_faces], float)}

    @classmethod
    def from_arrays(cls, arrays) -> "LocalMesh":
        d, z0, z1, n = (float(x) for x in arrays["scalars"])
        return cls(nodes=np.asarray(arrays["nodes"], float),
                   triangles=np.asarray(arrays["triangles"], np.int64), deflection=d,
                   z_range=(z0, z1), n_faces=int(n))


def polar(xy: np.ndarray) -> np.ndarray:
    """Polar angle from +y, clockwise (docs/theory.md conventions): ``atan2(x, y)``."""
    return np.arctan2(xy[..., 0], xy[..., 1])


def _faces_in_window(shape, half_angle: float, r_lo: float, r_hi: float):
    """Lateral faces (not normal to the axis) with every vertex inside the radial band and some
    part of their angular span inside ``|g| <= half_angle``."""
    from gearcad.solids.kernel import face_vertices, normal_to_axis, per_face

    faces, pts, start = face_vertices(shape)
    if not len(pts):
        return []
    r = np.hypot(pts[:, 0], pts[:, 1])
    g = polar(pts[:, :2])
    keep = ((per_face(r, start, np.minimum) >= r_lo) & (per_face(r, start, np.maximum) <= r_hi)
            & (per_face(pts[:, 1], start, np.minimum) > 0)
            & (per_face(g, start, np.maximum) >= -half_angle)
            & (per_face(g, start, np.minimum) <= half_angle))
    return [f for f, k in zip(faces, keep) if k and not normal_to_axis(f)]


def local_mesh(shape, half_angle: float, r_lo: float, r_hi: float,
               deflection: float = DEFLECTION, angular: float = ANGULAR,
               what: str = "part") -> LocalMesh:
    """Tessellate the faces of ``shape`` (an OCP TopoDS_Shape) that bound its teeth within
    ``half_angle`` of +y and between the radii ``r_lo`` and ``r_hi`` (module docstring)."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.IMeshTools import IMeshTools_MeshAlgoType, IMeshTools_Parameters
    from OCP.Message import Message_ProgressRange
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS, TopoDS_Compound

    faces = _faces_in_window(shape, half_angle, r_lo, r_hi)
    if not faces:
        raise BuildError(f"{what}: no tooth faces between the radii {r_lo:.4f} and "
                         f"{r_hi:.4f} mm near the +y axis")
    comp = TopoDS_Compound()
    bld = BRep_Builder()
    bld.MakeCompound(comp)
    for f in faces:
        bld.Add(comp, f)
    comp = BRepBuilderAPI_Copy(comp, True, False).Shape()   # shares edges among the copies
    p = IMeshTools_Parameters()
    p.Deflection = deflection
    p.Angle = angular
    p.Relative = False
    p.InParallel = False
    p.MeshAlgo = IMeshTools_MeshAlgoType.IMeshTools_MeshAlgoType_Watson
    BRepMesh_IncrementalMesh(comp, p, Message_ProgressRange())
    nodes, tris, worst, n = [], [], 0.0, 0
    ex = TopExp_Explorer(comp, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        ex.Next()
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(f, loc)
        if tri is None or tri.NbTriangles() == 0:
            raise BuildError(f"{what}: the tessellation left a tooth face without triangles")
        trsf = loc.Transformation()
        xyz = np.array([[q.X(), q.Y(), q.Z()] for q in
                        (tri.Node(i).Transformed(trsf) for i in range(1, tri.NbNodes() + 1))])
        t = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1
        tris.append(t + n)
        nodes.append(xyz)
        n += len(xyz)
        worst = max(worst, float(tri.Deflection()))
    nodes = np.vstack(nodes)
    return LocalMesh(nodes=nodes, triangles=np.vstack(tris), deflection=max(worst, 0.0),
                     z_range=(float(nodes[:, 2].min()), float(nodes[:, 2].max())),
                     n_faces=len(faces))


def section(mesh: LocalMesh, z: float, what: str = "part") -> np.ndarray:
    """The cut of the local mesh by the plane at ``z``: one open polyline (K, 2), ordered by
    increasing polar angle at its ends (from -x to +x)."""
    P, T = mesh.nodes, mesh.triangles
    s = P[:, 2] - z
    pts, keys = [], {}

    def point(i, j):
        a, b = (i, j) if i < j else (j, i)
        k = keys.get((a, b))
        if k is None:
            u = s[a] / (s[a] - s[b])
            q = P[a, :2] + u * (P[b, :2] - P[a, :2])
            # nodes shared by two faces are duplicated: merge coincident cut points
            key = (round(q[0] * 1e8), round(q[1] * 1e8))
            k = keys.get(key)
            if k is None:
                k = len(pts)
                pts.append(q)
                keys[key] = k
            keys[(a, b)] = k
        return k

    edges = []
    above = s > 0
    for tri in T:
        side = above[tri]
        if side.all() or not side.any():
            continue
        cut = [point(tri[e], tri[(e + 1) % 3]) for e in range(3)
               if side[e] != side[(e + 1) % 3]]
        if len(cut) == 2 and cut[0] != cut[1]:
            edges.append(cut)
    if not edges:
        raise BuildError(f"{what}: the plane z = {z:.4f} mm misses the tooth faces")
    adj: dict[int, list[int]] = {}
    for a, b in edges:
        adj.setdefault(a, []).append(b)
        adj.setdefault(b, []).append(a)
    ends = [k for k, v in adj.items() if len(v) == 1]
    if len(ends) != 2 or any(len(v) > 2 for v in adj.values()):
        raise BuildError(f"{what}: the section at z = {z:.4f} mm is not one open curve "
                         f"({len(ends)} ends): the tooth faces have a gap or overlap")
    order = [ends[0]]
    prev = None
    while True:
        nxt = [k for k in adj[order[-1]] if k != prev]
        if not nxt:
            break
        prev = order[-1]
        order.append(nxt[0])
    if len(order) != len(adj):
        raise BuildError(f"{what}: the section at z = {z:.4f} mm falls apart into pieces")
    line = np.array([pts[k] for k in order])
    if polar(line[0]) > polar(line[-1]):
        line = line[::-1]
    return line


def clip_window(line: np.ndarray, half_angle: float) -> np.ndarray:
    """The part of a polyline (ordered by increasing polar angle at its ends) inside
    ``|g| <= half_angle``, its end points put on the two bounding rays (on the chords)."""
    g = polar(line)
    inside = np.abs(g) <= half_angle
    idx = np.flatnonzero(inside)
    if idx.size == 0 or idx[0] == 0 or idx[-1] == len(line) - 1:
        raise BuildError("the section does not span the angular window")
    i0, i1 = idx[0], idx[-1]

    def on_ray(p, q, a):
        # point of the chord p -> q at polar angle a: cross((sin a, cos a), p + u (q - p)) = 0
        d = np.array([math.sin(a), math.cos(a)])
        cp = d[0] * p[1] - d[1] * p[0]
        cq = d[0] * q[1] - d[1] * q[0]
        u = cp / (cp - cq)
        return p + u * (q - p)

    first = on_ray(line[i0 - 1], line[i0], -half_angle)
    last = on_ray(line[i1], line[i1 + 1], half_angle)
    return np.vstack([first, line[i0:i1 + 1], last])


#: mm: two section vertices this close are one point: a repeated vertex is dropped, and a
#: vertex this close to the polyline's crossing of the +y axis becomes the crossing (moved
#: onto the axis) instead of getting a second vertex beside it
SAME_POINT = 1e-9


def split_at_axis(line: np.ndarray) -> np.ndarray:
    """Insert the polyline's crossing of the +y axis as a vertex (if it is not one). A vertex
    within :data:`SAME_POINT` of the crossing is moved onto the axis instead: a second vertex
    beside it would leave a segment of rounding length, whose direction (and so the side it
    gives a point nearest to it) is noise."""
    x = line[:, 0]
    k = np.flatnonzero((x[:-1] < 0) & (x[1:] > 0))
    if k.size == 0:
        return line
    k = int(k[0])
    p, q = line[k], line[k + 1]
    u = -p[0] / (q[0] - p[0])
    c = p + u * (q - p)
    c[0] = 0.0
    out = np.array(line, dtype=float)
    for j in (k, k + 1):
        if math.hypot(*(out[j] - c)) <= SAME_POINT:
            out[j] = c
            return out
    return np.vstack([out[:k + 1], c, out[k + 1:]])
