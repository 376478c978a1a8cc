"""Exports: STEP (per part and the coaxial assembly), binary STL, DXF profiles, design.json.

Every writer goes through :mod:`gearcad.atomic`; :func:`gearcad.solids.build_cmd.build_all`
additionally writes the whole folder under a temporary name and renames it when complete.

STL tolerance. The fitted CS arcs deviate from the exact conjugate points by about 0.03 um RMS
and 0.12 um at most (reference design), the FS profile is exact. A chord error well below that
on the flanks (default 0.01 um = 1e-5 mm) resolves the flank: an arc of radius 0.5 mm then gets
a segment every 0.7 degrees, about 40 per flank arc. Applied to the whole part it would explode
the mesh (the FS fillet and wall alone would need about 2 million triangles), so the tessellation
is two-level: the tooth faces (lateral faces of the toothed extrusion, in the band between the
root and tip circles) are meshed first with the fine tolerance, then the rest of the part with
the coarse one (default 1e-3 mm, 1 um: far below any machining tolerance on the wall, hub and
ring). The shared edges keep the discretisation of the finer face, so the mesh stays
watertight (tested). The faces swept straight along an arc (the CS flanks, tips and roots, the
modified FS flanks) are not given to the mesher at all: they are strips between their two
uniformly divided arcs (:mod:`gearcad.solids.stl`), which is exact to the chord tolerance and
takes half the FS's meshing time; the tori of the FS body's fillets are grids in their two
angles. Binary STL stores float32: at 34 mm its resolution is 4 nm.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcad.files.outputs import atomic_path
from gearcad.core.errors import BuildError
from gearcad.core.geometry2d import Arc, Line

STL_FLANK_TOLERANCE = 1e-5   # mm, chord error on the tooth faces
STL_BODY_TOLERANCE = 1e-3    # mm, chord error elsewhere
STL_ANGULAR_TOLERANCE = 0.1  # rad
ASSEMBLY_NAME = "harmonic_drive"


# ----------------------------------------------------------------------------------------------
# STEP


def export_step(shape, path, pcurves: bool = False, shared: bool = True) -> Path:
    """STEP AP214 with names and colours. The files carry the edges' 3D curves only: the
    p-curves (2D parameter-space curves of every edge on each of its faces, optional in STEP)
    made up two thirds of a toothed part's file, and readers rebuild them as they heal the
    shape (reading them in saves no time). ``pcurves=True`` writes them for a reader that
    insists. Each distinct geometric record is written once (:mod:`.step_compact`; ``shared=
    False`` writes the translator's text as it is)."""
    from build123d import export_step as _export

    from gearcad.solids.step_compact import compact_step

    with atomic_path(path) as tmp:
        if not _export(shape, str(tmp), write_pcurves=pcurves, timestamp="2000-01-01T00:00:00"):
            raise BuildError(f"{Path(path).name}: the STEP writer failed")
        if shared:
            Path(tmp).write_bytes(compact_step(Path(tmp).read_bytes()))
    return Path(path)


def assembly(parts: dict):
    """The three parts placed coaxially as manufactured, with names and colours. The children
    are copies (the same shapes, names and colours): a build123d compound adopts its children,
    and a part with a parent is no longer written to STEP as a part of its own."""
    import copy

    from build123d import Compound

    from gearcad.solids.dims import PART_NAMES

    kids = [copy.copy(parts[n]) for n in PART_NAMES]
    return Compound(children=kids, label=ASSEMBLY_NAME)


# ----------------------------------------------------------------------------------------------
# STL


def tooth_faces(shape, r_lo: float, r_hi: float):
    """Lateral faces of the toothed extrusion: not normal to the axis, and all their vertices
    between the radii r_lo and r_hi (the band of the teeth)."""
    from gearcad.solids.kernel import face_vertices, normal_to_axis, per_face

    faces, pts, start = face_vertices(shape)
    r = np.hypot(pts[:, 0], pts[:, 1])
    inside = ((r >= r_lo) & (r <= r_hi)).astype(float)
    ok = per_face(inside, start, np.minimum)
    # a face without vertices (a closed surface) counts as inside, as a vertex scan finds none
    ok = np.isnan(ok) | (ok == 1.0)
    return [f for f, k in zip(faces, ok) if k and not normal_to_axis(f)]


def _is_extrusion(face) -> bool:
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_SurfaceOfExtrusion

    return BRepAdaptor_Surface(face).GetType() == GeomAbs_SurfaceOfExtrusion


def extrusion_faces(shape):
    """Faces swept by a straight extrusion of a spline (the cam and bearing flanks)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_SurfaceOfExtrusion
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = []
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        ex.Next()
        if BRepAdaptor_Surface(f).GetType() == GeomAbs_SurfaceOfExtrusion:
            out.append(f)
    return out


def mesh(shape, fine_faces=(), fine_tol: float = STL_FLANK_TOLERANCE,
         coarse_tol: float = STL_BODY_TOLERANCE, angular: float = STL_ANGULAR_TOLERANCE,
         ruled_faces=(), strips: bool = True):
    """Two-level tessellation in place (see the module docstring): ``fine_faces`` (tooth
    faces) first with the fine tolerance, ``ruled_faces`` (spline extrusions, if any) with the
    coarse one, then the rest of the part, which reuses their edge discretisation. Of both,
    the faces swept straight along an arc (cylinders, extrusions of an arc) are strips between
    the uniformly divided arcs (:mod:`gearcad.solids.stl`), the other spline extrusions strips
    between the nodes the mesher puts on their two profile edges (:func:`strip_triangulate`);
    of the rest, the tori bounded by their parameter rectangle are grids in their two angles
    (:func:`gearcad.solids.stl.torus_faces`), the others meshed. ``strips=False`` meshes the
    arc faces and tori too (and strips only the spline extrusions): the mesher's
    tessellation, to compare with."""
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.IMeshTools import IMeshTools_MeshAlgoType, IMeshTools_Parameters
    from OCP.Message import Message_ProgressRange

    from gearcad.solids.imports import pool_allowed
    from gearcad.solids.kernel import compound
    from gearcad.solids.stl import strip_faces, torus_faces

    def params(deflection, algo, interior=True):
        p = IMeshTools_Parameters()
        p.Deflection = deflection
        p.Angle = angular
        if not interior:
            # a spline extrusion is still split along its spline by the NURBS range splitter
            # under the interior deflection; along the axis it is straight, and across it the
            # boundary nodes already hold the chord error: the interior gets the coarse one
            p.DeflectionInterior = max(deflection, coarse)
            p.AngleInterior = 0.5
        p.Relative = False
        p.InParallel = pool_allowed()    # faces meshed on all cores
        p.MeshAlgo = algo
        p.InternalVerticesMode = interior
        p.ControlSurfaceDeflection = interior
        return p

    # Delabella triangulates the long-boundary planar caps of the toothed parts far faster
    # than Watson, but has been seen to give up on a face (the cam cap); then the whole part
    # is meshed again with Watson. A face without triangulation is an error, never a hole.
    coarse = max(coarse_tol, fine_tol)
    fine_ids = set(map(hash, fine_faces))
    ruled_faces = [f for f in ruled_faces if hash(f) not in fine_ids]
    for algo in (IMeshTools_MeshAlgoType.IMeshTools_MeshAlgoType_Delabella,
                 IMeshTools_MeshAlgoType.IMeshTools_MeshAlgoType_Watson):
        BRepTools.Clean_s(shape)
        done = strip_faces([(f, fine_tol) for f in fine_faces]
                           + [(f, coarse) for f in ruled_faces], angular) if strips else set()
        fine_rest = [f for f in fine_faces if hash(f) not in done]
        fine_ruled = [f for f in fine_rest if _is_extrusion(f)]
        fine_analytic = [f for f in fine_rest if not _is_extrusion(f)]
        ruled_rest = [f for f in ruled_faces if hash(f) not in done]
        # Watson is the faster one on the many small tooth faces
        watson = IMeshTools_MeshAlgoType.IMeshTools_MeshAlgoType_Watson
        if fine_analytic:
            BRepMesh_IncrementalMesh(compound(fine_analytic), params(fine_tol, watson),
                                     Message_ProgressRange())
        if fine_ruled:
            # a spline extrusion is straight along the axis: the triangles between the fine
            # nodes of its two profile edges lie on it to the edges' chord error. Interior
            # nodes under surface-deflection control would only fill it (hundreds of MB)
            BRepMesh_IncrementalMesh(compound(fine_ruled), params(fine_tol, watson, False),
                                     Message_ProgressRange())
        if ruled_rest:
            BRepMesh_IncrementalMesh(compound(ruled_rest), params(coarse, watson, False),
                                     Message_ProgressRange())
        if strips:
            torus_faces(shape, coarse, angular)
        BRepMesh_IncrementalMesh(shape, params(coarse, algo), Message_ProgressRange())
        if _all_faces_meshed(shape):
            for f in fine_ruled:
                strip_triangulate(f)
            return
    raise BuildError("the tessellation left a face without triangles")


def strip_triangulate(face) -> None:
    """Replace the triangulation of a straight extrusion (a spline flank) by a strip between
    the nodes of its two profile edges: each triangle spans one chord of one profile and a
    node of the other, so it lies on the face to the profiles' chord error. (BRepMesh's
    NURBS splitter puts interior nodes on such a face and joins them to boundary nodes across
    several chords.) The profile edges keep their nodes, so the neighbouring faces still
    share them: the mesh stays watertight."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.Poly import Poly_PolygonOnTriangulation, Poly_Triangle, Poly_Triangulation
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None or not tri.HasUVNodes():
        return
    edges = []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge(ex.Current())
        ex.Next()
        pol = BRep_Tool.PolygonOnTriangulation_s(e, tri, loc)
        if pol is None:
            return
        idx = [pol.Node(i) for i in range(1, pol.NbNodes() + 1)]
        uv = np.array([(tri.UVNode(i).X(), tri.UVNode(i).Y()) for i in idx])
        edges.append((e, pol, idx, uv))
    # the profiles run along u (the spline), the straight edges along v (the axis)
    profiles = sorted(edges, key=lambda t: -len(t[2]))[:2]
    if len(profiles) < 2 or len(profiles[1][2]) < 3:
        return
    lo, hi = sorted(profiles, key=lambda t: t[3][:, 1].mean())
    if np.ptp(lo[3][:, 1]) > 1e-9 * (1 + abs(lo[3][0, 1])) or \
            np.ptp(hi[3][:, 1]) > 1e-9 * (1 + abs(hi[3][0, 1])):
        return                                  # not an extrusion's profile pair
    nodes, uvs, remap = [], [], {}
    for _, _, idx, uv in (lo, hi):
        for i, q in zip(idx, uv):
            if i not in remap:
                remap[i] = len(nodes) + 1
                nodes.append(tri.Node(i))
                uvs.append(q)
    b = sorted(set(remap[i] for i in lo[2]), key=lambda k: uvs[k - 1][0])
    t = sorted(set(remap[i] for i in hi[2]), key=lambda k: uvs[k - 1][0])
    out = []
    i = j = 0
    while i < len(b) - 1 or j < len(t) - 1:
        if j == len(t) - 1 or (i < len(b) - 1 and uvs[b[i + 1] - 1][0] <= uvs[t[j + 1] - 1][0]):
            out.append((b[i], b[i + 1], t[j]))
            i += 1
        else:
            out.append((b[i], t[j + 1], t[j]))
            j += 1
    from OCP.gp import gp_Pnt2d

    new = Poly_Triangulation(len(nodes), len(out), True)
    for k, (p, q) in enumerate(zip(nodes, uvs), start=1):
        new.SetNode(k, p)
        new.SetUVNode(k, gp_Pnt2d(float(q[0]), float(q[1])))
    for k, (n1, n2, n3) in enumerate(out, start=1):
        new.SetTriangle(k, Poly_Triangle(n1, n2, n3))
    bld = BRep_Builder()
    polys = []
    for e, pol, idx, _ in edges:
        if not all(i in remap for i in idx):
            return                       # a straight edge with nodes of its own: leave it
        np_ = Poly_PolygonOnTriangulation(len(idx), pol.HasParameters())
        for k, i in enumerate(idx, start=1):
            np_.SetNode(k, remap[i])
            if pol.HasParameters():
                np_.SetParameter(k, pol.Parameter(k))
        polys.append((e, np_))
    bld.UpdateFace(face, new)
    for e, np_ in polys:
        bld.UpdateEdge(e, np_, new, loc)



def _all_faces_meshed(shape) -> bool:
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        tri = BRep_Tool.Triangulation_s(TopoDS.Face(ex.Current()), TopLoc_Location())
        if tri is None or tri.NbTriangles() == 0:
            return False
        ex.Next()
    return True


def export_stl(part, path, band=None, fine_tol: float = STL_FLANK_TOLERANCE,
               coarse_tol: float = STL_BODY_TOLERANCE, strips: bool = True) -> Path:
    """Binary STL of one part. ``band`` = (r_lo, r_hi) of the toothed faces, or None;
    ``strips``: see :func:`mesh`."""
    from OCP.StlAPI import StlAPI_Writer

    shape = part.wrapped
    faces = tooth_faces(shape, *band) if band else []
    mesh(shape, faces, fine_tol, coarse_tol, ruled_faces=extrusion_faces(shape), strips=strips)
    w = StlAPI_Writer()
    w.ASCIIMode = False
    with atomic_path(path) as tmp:
        if not w.Write(shape, str(tmp)):
            raise BuildError(f"{Path(path).name}: the STL writer failed")
    return Path(path)


# ----------------------------------------------------------------------------------------------
# DXF


def _add_chain(msp, pieces, layer: str):
    for pc in pieces:
        p = pc.prim
        if isinstance(p, Line):
            msp.add_line(p.start, p.end, dxfattribs={"layer": layer})
        elif isinstance(p, Arc):
            a0 = math.degrees(math.atan2(p.start[1] - p.center[1], p.start[0] - p.center[0]))
            a1 = math.degrees(math.atan2(p.end[1] - p.center[1], p.end[0] - p.center[0]))
            if p.sweep < 0:      # DXF arcs run counter-clockwise from start to end angle
                a0, a1 = a1, a0
            msp.add_arc(p.center, p.radius, a0, a1, dxfattribs={"layer": layer})
        else:
            raise BuildError(f"DXF layer {layer}: only arcs and lines are written, got "
                             f"{p.kind}")


def export_dxf(analysis, path) -> Path:
    """FS and CS tooth outlines in the gear frame (mm), as closed chains of ARC and LINE
    entities: layer FS_TOOTH (tooth 0 closed by its root circle), CS_SPACE (tooth space 0
    closed by the tip circle), FS_OUTLINE and CS_OUTLINE (the whole toothed outlines of the FS
    rim and of the CS ring, for wire EDM). The CS always uses the fitted arcs. A modified
    flexspline adds FS_TOOTH_Z<z> per section it is built through (z in mm from the front end
    face, the point written as an underscore): tooth 0 of that section, closed by its root
    circle."""
    import ezdxf

    from gearcad.solids.outline import cs_outline, cs_space_closed, fs_outline, fs_tooth_closed

    d = analysis.design
    doc = ezdxf.new("R2010", setup=False)
    doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    layers = {"FS_TOOTH": fs_tooth_closed(analysis.profile, d.r_m),
              "CS_SPACE": cs_space_closed(analysis.cs),
              "FS_OUTLINE": fs_outline(analysis.profile, d.r_m, d.z1),
              "CS_OUTLINE": cs_outline(analysis.cs)}
    colors = {"FS_TOOTH": 1, "CS_SPACE": 3, "FS_OUTLINE": 5, "CS_OUTLINE": 6}
    mod = analysis.modification
    if mod is not None and mod.any:
        # the modified flexspline: tooth 0 of each section it is built through
        from gearcad.core.modification import section_profile
        from gearcad.solids.dims import part_dims
        from gearcad.solids.modified import section_positions

        b = part_dims(d, analysis).flexspline.face_width
        for z in section_positions(mod, b):
            name = f"FS_TOOTH_Z{z:.3f}".replace(".", "_")
            layers[name] = fs_tooth_closed(section_profile(d, mod, float(mod.zeta(z))), d.r_m)
            colors[name] = 2
    for name, pieces in layers.items():
        doc.layers.add(name, color=colors[name])
        _add_chain(msp, pieces, name)
    return save_dxf(doc, path)


def save_dxf(doc, path) -> Path:
    """Write an ezdxf document atomically with fixed metadata (the dates 2000-01-01, constant
    GUIDs), as the STEP files carry a fixed time stamp: the same design writes the same
    file."""
    import ezdxf
    from ezdxf.document import ezdxf_marker_string

    fixed = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        # the marker ezdxf put in when the document was made carries that moment
        doc.ezdxf_metadata()["CREATED_BY_EZDXF"] = ezdxf_marker_string()
        with atomic_path(path) as tmp:
            doc.saveas(tmp)
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = fixed
    return Path(path)


def read_dxf_chains(path) -> dict:
    """Re-read a profiles.dxf: per layer that holds entities, the entity types, their count
    and each entity's end points (None for another entity type)."""
    import ezdxf

    doc = ezdxf.readfile(str(path))
    out = {}
    for layer in dict.fromkeys(e.dxf.layer for e in doc.modelspace()):
        ents = [e for e in doc.modelspace() if e.dxf.layer == layer]
        segs = []
        for e in ents:
            if e.dxftype() == "LINE":
                segs.append((np.array(e.dxf.start)[:2], np.array(e.dxf.end)[:2]))
            elif e.dxftype() == "ARC":
                c, r = np.array(e.dxf.center)[:2], e.dxf.radius
                a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
                p0 = c + r * np.array([math.cos(a0), math.sin(a0)])
                p1 = c + r * np.array([math.cos(a1), math.sin(a1)])
                segs.append((p0, p1))
            else:
                segs.append(None)
        out[layer] = {"types": sorted({e.dxftype() for e in ents}), "n": len(ents),
                      "segments": segs}
    return out


# ----------------------------------------------------------------------------------------------
# cutting data


def offset_chain(prims, offset: float) -> list:
    """A closed chain of arcs and lines (minor arcs) offset by ``offset`` mm to its right
    (into the region a clockwise contour encloses). Tangent joints stay joined; at a corner
    where the offset pieces part, an arc about the corner joins them (the wire rolls round it);
    where they cross (two arcs), both are trimmed to the crossing nearest the corner."""
    from gearcad.core.geometry2d import circle_circle

    if offset == 0:
        return list(prims)
    geo = []            # [kind, centre or None, radius or normal, start, end, sweep sign]
    for p in prims:
        if isinstance(p, Line):
            t = p.tangent_at_start()
            nrm = np.array([t[1], -t[0]]) * offset
            geo.append(["line", None, None, np.add(p.start, nrm), np.add(p.end, nrm)])
        else:
            c = np.asarray(p.center)
            r = p.radius + offset if p.sweep > 0 else p.radius - offset
            if r <= 0:
                raise BuildError(f"wire offset {offset:g} mm: an arc of radius {p.radius:.4f} "
                                 f"mm vanishes")
            f = r / p.radius
            geo.append(["arc", c, r, c + f * (np.asarray(p.start) - c),
                        c + f * (np.asarray(p.end) - c)])
    n = len(geo)
    fillets = {}
    for i in range(n):
        a, b = geo[i], geo[(i + 1) % n]
        if float(np.hypot(*(a[4] - b[3]))) < 1e-9:
            continue
        corner = np.asarray(prims[i].end)
        t0, t1 = prims[i].tangent_at_end(), prims[(i + 1) % n].tangent_at_start()
        turn = float(t0[0] * t1[1] - t0[1] * t1[0])
        if turn * offset > 0:        # the offsets part: the wire rolls round the corner
            fillets[i] = Arc(tuple(corner), abs(offset), tuple(a[4]), tuple(b[3]))
        elif a[0] == "arc" and b[0] == "arc":
            x = circle_circle(a[1], a[2], b[1], b[2])
            if not x:
                raise BuildError(f"wire offset {offset:g} mm: the offset arcs do not meet")
            q = min(x, key=lambda v: float(np.hypot(*(v - corner))))
            a[4], b[3] = q, q
        else:
            raise BuildError(f"wire offset {offset:g} mm: a corner at a straight piece")
    out = []
    for i, g in enumerate(geo):
        if g[0] == "line":
            out.append(Line(tuple(g[3]), tuple(g[4])))
        else:
            out.append(Arc(tuple(g[1]), g[2], tuple(g[3]), tuple(g[4])))
        if i in fillets:
            out.append(fillets[i])
    return out


def cutting_contour(analysis, wire_offset: float = 0.0) -> list:
    """CS tooth space 0 closed across its opening by the tip circle (arcs and lines, gear
    frame), offset by ``wire_offset`` mm into the space (the wire-centre path: wire radius plus
    spark gap; 0: the contour itself)."""
    from gearcad.solids.outline import cs_space_closed

    prims = [p.prim for p in cs_space_closed(analysis.cs)]
    return offset_chain(prims, wire_offset)


def export_cutting_dxf(analysis, path, wire_offset: float = 0.0) -> Path:
    """The CS tooth space as one closed contour for wire EDM (layer CS_SPACE_CUT: ARC and LINE
    only, gear frame, mm), and, where ``wire_offset`` is given, the wire-centre path (layer
    WIRE_PATH)."""
    import ezdxf

    doc = ezdxf.new("R2010", setup=False)
    doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    layers = {"CS_SPACE_CUT": cutting_contour(analysis, 0.0)}
    if wire_offset:
        layers["WIRE_PATH"] = cutting_contour(analysis, wire_offset)
    from gearcad.solids.outline import Piece

    for i, (name, prims) in enumerate(layers.items()):
        doc.layers.add(name, color=[1, 5][i])
        _add_chain(msp, [Piece(p, False) for p in prims], name)
    return save_dxf(doc, path)


def export_flank_points(analysis, path) -> Path:
    """The exact conjugate points of the right flank of CS tooth space 0 (gear frame, ordered
    from the root circle to the tip circle) with unit normals pointing out of the material into
    the space, as CSV: ``x_mm, y_mm, nx, ny, radius_mm``."""
    pts = np.asarray(analysis.cs.exact_points, float)
    t = np.gradient(pts, axis=0)
    t /= np.hypot(t[:, 0], t[:, 1])[:, None]
    n = np.column_stack([t[:, 1], -t[:, 0]])
    n *= np.where(n[:, 0] < 0, 1.0, -1.0)[:, None]     # the space lies at smaller x
    rows = ["# exact conjugate CS flank (right side of tooth space 0, gear frame, mm); "
            "normals out of the material",
            "x_mm,y_mm,nx,ny,radius_mm"]
    for p, q in zip(pts, n):
        rows.append(f"{p[0]:.9f},{p[1]:.9f},{q[0]:.9f},{q[1]:.9f},{math.hypot(*p):.9f}")
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(rows) + "\n")
    return Path(path)
