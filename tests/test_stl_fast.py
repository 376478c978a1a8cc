"""The STL strips of straight-swept arc faces (gearcad.solids.stl) against the exact surfaces
and against the mesher's own tessellation, on a part whose every surface is known in closed
form: a disc with twelve round notches and a bore, extruded straight (cylinders) and slanted
(surfaces of linear extrusion of circles, as the modified FS flanks are)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

pytest.importorskip("build123d")

from gearcad.solids import export as E  # noqa: E402
from gearcad.solids.stl import arc_segments, strip_faces  # noqa: E402

R_OUT, R_NOTCH, R_PITCH, R_BORE, N, H = 20.0, 2.5, 20.0, 8.0, 12, 6.0
TOL = 1e-4           # chord tolerance of the test (coarser than the STL default: fast)


def notched_disc(slant: float):
    from build123d import BuildSketch, Circle, Mode, PolarLocations, extrude

    with BuildSketch() as sk:
        Circle(R_OUT)
        with PolarLocations(R_PITCH, N):
            Circle(R_NOTCH, mode=Mode.SUBTRACT)
        Circle(R_BORE, mode=Mode.SUBTRACT)
    return extrude(sk.sketch, amount=H, dir=(slant, 0.0, 1.0))


def surface_distance(p, slant: float):
    """Distance of points to the nearest lateral surface of :func:`notched_disc`, measured in
    the section plane (the sections are translates of the sketch by ``slant * z`` in x)."""
    q = p[:, :2] - np.column_stack([slant * p[:, 2], np.zeros(len(p))])
    r = np.hypot(q[:, 0], q[:, 1])
    d = np.minimum(np.abs(r - R_OUT), np.abs(r - R_BORE))
    for k in range(N):
        a = 2 * math.pi * k / N
        c = R_PITCH * np.array([math.sin(a), math.cos(a)])
        d = np.minimum(d, np.abs(np.hypot(q[:, 0] - c[0], q[:, 1] - c[1]) - R_NOTCH))
    return d


def test_arc_segments_meet_the_chord_and_angle_limits_and_no_fewer_would():
    rng = random.Random(7)
    for _ in range(2000):
        r = 10 ** rng.uniform(-2, 2)
        span = rng.uniform(1e-4, 2 * math.pi) * rng.choice((-1, 1))
        tol = 10 ** rng.uniform(-7, -1)
        ang = rng.uniform(0.02, 0.5)
        n = arc_segments(r, span, tol, ang)
        step = abs(span) / n
        assert step <= ang * (1 + 1e-9)
        assert r * (1 - math.cos(step / 2)) <= tol * (1 + 1e-9) or tol >= r
        if n > 1:
            wider = abs(span) / (n - 1)
            assert wider > ang or r * (1 - math.cos(wider / 2)) > tol


@pytest.mark.parametrize("slant", [0.0, 0.15])
def test_strips_take_every_bounded_arc_face_and_lie_on_the_surface(slant, tmp_path):
    """The 24 faces between two arcs and two straight edges (twelve notches, twelve pieces of
    the rim) are strips; the bore (a closed cylinder) and the caps are left to the mesher. The
    STL is watertight with consistent winding, its vertices lie on the exact surfaces, its
    triangles' centroids within the chord tolerance of them, and its volume within area x
    tolerance of the solid's, as the mesher's tessellation is."""
    import trimesh

    part = notched_disc(slant)
    assert part.is_valid
    from OCP.BRepTools import BRepTools

    shape = part.wrapped
    done = strip_faces([(f.wrapped, TOL) for f in part.faces()], E.STL_ANGULAR_TOLERANCE)
    assert len(done) == 2 * N
    BRepTools.Clean_s(shape)

    meshes = {}
    for strips in (False, True):
        path = tmp_path / f"part-{strips}.stl"
        E.export_stl(part, path, (0.0, 1e3), fine_tol=TOL, coarse_tol=TOL, strips=strips)
        m = trimesh.load(path)
        assert m.is_watertight and m.is_winding_consistent, strips
        assert m.volume > 0
        assert abs(m.volume - part.volume) <= part.area * TOL, strips
        meshes[strips] = m
    m = meshes[True]
    side = np.abs(np.asarray(m.face_normals)[:, 2]) < 0.99
    v = np.asarray(m.vertices, float)
    on_side = np.unique(np.asarray(m.faces)[side])
    assert surface_distance(v[on_side], slant).max() < 5e-6          # float32 coordinates
    c = np.asarray(m.triangles_center, float)[side]
    dev = surface_distance(c, slant)
    assert dev.max() <= TOL + 5e-6
    # and not needlessly fine: the chords use most of the tolerance somewhere
    assert dev.max() > 0.3 * TOL
    # the strips and the mesher's triangles describe the same surfaces
    gap = trimesh.proximity.closest_point(meshes[False], c[::7])[1]
    assert gap.max() <= 2 * TOL + 5e-6


def test_faces_that_are_not_strips_are_left_untouched():
    """A sphere and a cone are no straight-swept arc faces: nothing is done to them."""
    from build123d import Cone, Sphere

    for solid in (Sphere(5), Cone(4, 1, 3)):
        faces = [(f.wrapped, TOL) for f in solid.faces()]
        assert strip_faces(faces, E.STL_ANGULAR_TOLERANCE) == set()


# ----------------------------------------------------------------------------------------------
# tori (the fillets of a revolved body)

TOL_T = 1e-3         # the STL's body tolerance: the mesher itself is slow on tori finer

def filleted_ring(rng, arc_deg: float):
    """A revolved L-shaped section with all six corners filleted: five convex fillets (three
    on the outer half of their torus, two on the inner half, where the surface is a saddle)
    and one concave fillet in the reflex corner; ``arc_deg`` of revolution (360: the tori have
    a seam)."""
    from build123d import Axis, BuildSketch, Plane, Polygon, fillet, revolve

    r0 = rng.uniform(6.0, 15.0)                  # inner radius of the section
    w, h = rng.uniform(4.0, 8.0), rng.uniform(4.0, 8.0)
    t = rng.uniform(1.5, 0.45 * min(w, h))       # leg thickness of the L
    pts = [(r0, 0), (r0 + w, 0), (r0 + w, t), (r0 + t, t), (r0 + t, h), (r0, h)]
    rf = rng.uniform(0.3, 0.45 * t)
    with BuildSketch(Plane.XZ) as sk:
        Polygon(*pts, align=None)
        fillet(sk.vertices(), radius=rf)
    return revolve(sk.sketch, Axis.Z, revolution_arc=arc_deg)


def _torus_deviation(face, tri_pts):
    """Distances of points to the exact torus of ``face`` (closed form about its axis)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface

    tor = BRepAdaptor_Surface(face, False).Torus()
    ax = tor.Position()
    o, z = np.array(ax.Location().Coord()), np.array(ax.Direction().Coord())
    q = tri_pts - o
    hz = q @ z
    rr = np.linalg.norm(q - np.outer(hz, z), axis=1)
    return np.abs(np.hypot(rr - tor.MajorRadius(), hz) - tor.MinorRadius())


@pytest.mark.parametrize("seed,arc", [(1, 360.0), (2, 360.0), (3, 137.0)])
def test_torus_grids_lie_on_the_torus_within_the_tolerance_and_stay_watertight(seed, arc,
                                                                                tmp_path):
    """Every torus face of a filleted ring (seamed or not, convex, saddle or concave) is a
    grid: its nodes on the exact torus, every point of its triangles within the chord
    tolerance of it (sampled at the corners, edge midpoints and inner points of each
    triangle), most of the tolerance used somewhere; the mesher keeps the grids and meshes the
    planes and cylinders onto their nodes: the STL is watertight with consistent winding and
    its volume is the solid's to area x tolerance."""
    import trimesh
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_Torus
    from OCP.TopLoc import TopLoc_Location

    from gearcad.solids.stl import _torus_grid, torus_faces

    part = filleted_ring(random.Random(seed), arc)
    assert part.is_valid
    shape = part.wrapped
    tori = [f.wrapped for f in part.faces()
            if BRepAdaptor_Surface(f.wrapped, False).GetType() == GeomAbs_Torus]
    assert len(tori) == 6
    done = torus_faces(shape, TOL_T, E.STL_ANGULAR_TOLERANCE)
    assert done == set(map(hash, tori))
    BRepTools.Clean_s(shape)

    path = tmp_path / "ring.stl"
    E.export_stl(part, path, None, fine_tol=TOL_T, coarse_tol=TOL_T)
    m = trimesh.load(path)
    assert m.is_watertight and m.is_winding_consistent
    assert abs(m.volume - part.volume) <= part.area * TOL_T
    bary = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [.5, .5, 0], [0, .5, .5], [.5, 0, .5],
                     [1 / 3, 1 / 3, 1 / 3], [.6, .2, .2], [.2, .6, .2], [.2, .2, .6]])
    worst = 0.0
    for f in tori:
        t = BRep_Tool.Triangulation_s(f, TopLoc_Location())
        assert t is not None and t.Deflection() == TOL_T
        # the grid itself, kept by the mesher
        assert t.NbTriangles() == len(_torus_grid(f, TOL_T, E.STL_ANGULAR_TOLERANCE)[1])
        p = np.array([t.Node(i).Coord() for i in range(1, t.NbNodes() + 1)])
        tri = np.array([t.Triangle(i).Get() for i in range(1, t.NbTriangles() + 1)]) - 1
        assert _torus_deviation(f, p).max() < 1e-9
        s = np.einsum("kw,twd->tkd", bary, p[tri]).reshape(-1, 3)
        dev = _torus_deviation(f, s).max()
        assert dev <= TOL_T * (1 + 1e-9)
        worst = max(worst, dev)
    assert worst > 0.3 * TOL_T


def test_tori_not_bounded_by_their_parameter_rectangle_are_left_to_the_mesher(tmp_path):
    """A whole torus (closed in both angles) and a torus face cut by a plane off its
    parameter lines are not grids; the mesher meshes them and the STL is still closed."""
    import trimesh
    from build123d import Box, Torus

    whole = Torus(10, 2)
    assert torus_faces_done(whole) == set()
    cut = Torus(10, 2) - Box(30, 30, 30).translate((15 + 4, 0, 0))
    assert torus_faces_done(cut) == set()
    for i, part in enumerate((whole, cut)):
        path = tmp_path / f"t{i}.stl"
        E.export_stl(part, path, None, fine_tol=TOL_T, coarse_tol=TOL_T)
        m = trimesh.load(path)
        assert m.is_watertight and abs(m.volume - part.volume) <= part.area * TOL_T


def torus_faces_done(part):
    from OCP.BRepTools import BRepTools

    from gearcad.solids.stl import torus_faces

    done = torus_faces(part.wrapped, TOL_T, E.STL_ANGULAR_TOLERANCE)
    BRepTools.Clean_s(part.wrapped)
    return done


def test_face_table_is_made_once_per_shape_and_is_the_faces_vertices():
    """The table of faces and vertex points (solids.kernel.face_vertices) against each face's
    own vertices; asked again for the same shape it is the same table, read-only; the shape
    placed elsewhere (the same faces under another location) gets its own."""
    from build123d import Location
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from gearcad.solids.kernel import face_vertices

    part = notched_disc(0.0)
    faces, pts, start = table = face_vertices(part.wrapped)
    assert len(faces) == len(part.faces())
    for k, f in enumerate(faces):
        ex, own = TopExp_Explorer(f, TopAbs_VERTEX), []
        while ex.More():
            own.append(BRep_Tool.Pnt_s(TopoDS.Vertex(ex.Current())).Coord())
            ex.Next()
        assert np.array_equal(pts[start[k]:start[k + 1]], np.array(own).reshape(-1, 3))
    assert face_vertices(part.wrapped) is table
    with pytest.raises(ValueError):
        pts[0, 0] = 1.0
    moved = part.moved(Location((5, 0, 0)))        # the same faces, placed elsewhere
    other = face_vertices(moved.wrapped)
    assert other is not table
    assert np.allclose(other[1], pts + [5, 0, 0])
