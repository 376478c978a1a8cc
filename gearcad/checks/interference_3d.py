"""A planar cross-check of the 2D engine with trimesh and python-fcl: **not** a check of the
parts. It tessellates the 2D engine's own outlines (the FS half teeth and the CS ring of
:mod:`gearcad.checks.clearance`), extrudes them into prisms of one height and moves them in the
plane, so its distances are the 2D engine's again, measured another way. It is kept as an
independent test of the 2D engine's distances (tests and benchmarks) and is not a stage of the
check: the parts as built, over the face width, are judged by the mesh check of the built parts
(:mod:`gearcad.checks.parts_check`, docs/theory.md section 6).

The only check module that imports trimesh (lazily, inside the functions). The FS tooth is
tessellated once, as two prisms (its right half and its left half, so that each flank gets
its own verdict), and placed per tooth and WG angle by a rigid transform; the CS is one prism
of its whole toothed ring. Both are extruded over the face width.

- Tessellation: every arc becomes chords with a sagitta of at most ``tol`` (mm), so each
  outline moves by at most ``tol`` and a 3D clearance differs from the exact 2D one by at most
  ``2 tol``: where ``|c_2D| < 2 tol`` the two verdicts may legitimately disagree.
- Clear pairs: fcl's distance between the two BVH meshes (exact for the triangles).
- Colliding pairs: fcl reports the collision, but its mesh-mesh ``penetration_depth`` has no
  global meaning (fcl issues #491, #574: it is local to one triangle pair, and the signed
  distance of meshes in collision is 0). The depth is therefore measured as the deepest vertex
  of the placed FS half-tooth inside the CS mesh (trimesh signed distance); it samples the
  overlap at the chord vertices, so it can fall short of the true depth by the overlap's
  variation between two vertices.

Global placement (tooth ``i`` at WG turn ``theta`` relative to the CS): its undeformed position
``phi = 2 pi i / z1 + (z2/z1) theta`` is reduced to the lobe ``l`` it lies in, the tooth is
placed in the frame of CS space ``j = i + l (z2 - z1) / n`` by the exact pose, and that frame is
turned clockwise by ``j 2 pi / z2``: the ring is not re-framed per tooth.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from gearcad.checks.clearance import ClearanceEngine, fs_right_side, tooth_phi, wg_angles
from gearcad.core.geometry2d import chain_points, s1_to_s2

DEFAULT_TOL = 2e-5   # mm: 0.02 um chord sagitta; 2D/3D agreement band 2 tol = 0.04 um


def _extrude(poly_xy: np.ndarray, height: float, holes=()):
    import trimesh
    from shapely.geometry import Polygon

    poly = Polygon(poly_xy, holes=list(holes))
    if not poly.is_valid:
        from shapely.validation import explain_validity

        raise ValueError(f"tessellated outline is not a valid polygon: {explain_validity(poly)}")
    return trimesh.creation.extrude_polygon(poly, height)


def fs_half_tooth_outline(profile, tol: float, rim: float = 0.1) -> np.ndarray:
    """Closed outline in S1 of the right half of the FS tooth, down to ``rim`` below the root."""
    side = fs_right_side(profile)
    pts = chain_points(side, tol)
    x_half = math.pi * profile.module / 2
    y0 = profile.y_root - rim
    end = np.array([[x_half, profile.y_root], [x_half, y0], [0.0, y0]])
    return np.vstack([pts, end])


def half_tooth_outline(side: list, tol: float, rim: float = 0.1) -> np.ndarray:
    """Closed outline in S1 of the right half of the FS tooth from its right side (half tip
    line, flank and, where the engine models it, the rim arc to the point M midway to the next
    tooth), closed ``rim`` below its lowest point."""
    pts = np.vstack([chain_points(side, tol), [side[-1].end]])
    end, y0 = pts[-1], pts[:, 1].min() - rim
    return np.vstack([pts, [[end[0], y0], [0.0, y0]]])


def _side_outlines(engine: ClearanceEngine, phi: float, tol: float):
    """The right and left half-tooth outlines at the pose of ``phi`` (S1): the right side at
    ``phi`` and the mirror image of the right side at ``-phi`` (the rim between two teeth
    differs ahead of and behind the tooth)."""
    right = half_tooth_outline(engine.side_at(phi), tol)
    left = half_tooth_outline(engine.side_at(-phi), tol)[::-1] * [-1.0, 1.0]
    return right, left


def _rim_parts(engine: ClearanceEngine, phi: np.ndarray, tol: float, rim: float = 0.1):
    """The half-tooth split in two for the per-placement rim: the fixed part A (half tip line,
    flank down to the root point D, closed straight down from D to ``rim`` below the root)
    and, per placement, the part B beyond D: the concave arc continued to the joint E, the rim
    arc to M, closed down to 20 um below the lowest rim point and back under D. Together they
    cover the half-tooth of :func:`half_tooth_outline` down to 20 um below the rim (deeper,
    anything from outside has crossed B first), so the distance to it is the smaller of the
    two distances and it collides where either does. Every B has the same number of chords
    (the most any placement needs for ``tol``). Returns (A_right, B_right (n, k, 2), A_left,
    B_left); the left half at ``phi`` is the mirror image of the right half at ``-phi``."""
    prof = engine.profile
    side = fs_right_side(prof)[:-1]                  # half tip line, convex, BC, concave to D
    D = np.asarray(prof.D, float)
    y0 = D[1] - rim
    a_right = np.vstack([chain_points(side, tol), [D, [D[0], y0], [0.0, y0]]])
    mirror = np.array([-1.0, 1.0])
    ox, oy = prof.Of
    rf = prof.tooth.rho_f
    out = []
    for sign in (1.0, -1.0):
        r = engine.rim(engine.reduce(sign * np.asarray(phi, float)))
        E, M, cy, R = r.joint, r.end, np.asarray(r.center_y), np.asarray(r.radius)
        # chords: concave arc D -> E (a few micrometres) and rim arc E -> M, sagitta <= tol
        t_d = math.atan2(oy - D[1], ox - D[0])
        t_e = np.arctan2(oy - E[:, 1], ox - E[:, 0])
        n_c = max(1, int(np.ceil(np.sqrt(np.max(rf * np.abs(t_e - t_d) ** 2 / 8) / tol))))
        a_e = np.arctan2(E[:, 0], E[:, 1] - cy)
        a_m = np.arctan2(M[:, 0], M[:, 1] - cy)
        n_r = max(1, int(np.ceil(np.sqrt(np.max(R * (a_m - a_e) ** 2 / 8) / tol))))
        u = np.linspace(0.0, 1.0, n_c + 1)[None, :]
        tc = t_d + (t_e[:, None] - t_d) * u
        conc = np.stack([ox - rf * np.cos(tc), oy - rf * np.sin(tc)], -1)      # D .. E
        v = np.linspace(0.0, 1.0, n_r + 1)[None, 1:]
        ar = a_e[:, None] + (a_m - a_e)[:, None] * v
        rim_pts = np.stack([R[:, None] * np.sin(ar), cy[:, None] + R[:, None] * np.cos(ar)],
                           -1)                                                  # .. M
        conc[:, 0] = D                                 # the shared vertex, exactly
        rim_pts[:, -1] = M
        yb = (np.minimum(M[:, 1], E[:, 1]) - 0.02)[:, None]
        close = np.stack([np.column_stack([M[:, 0], yb[:, 0]]),
                          np.column_stack([np.full(len(M), D[0]), yb[:, 0]])], 1)
        b = np.concatenate([conc, rim_pts, close], axis=1)
        out.append(b if sign > 0 else b[:, ::-1] * mirror)
    return a_right, out[0], a_right[::-1] * mirror, out[1]


def cs_ring_outline(cs, tol: float) -> np.ndarray:
    """The toothed inner outline of the CS ring (all ``z2`` spaces), S2, closed polyline."""
    one = chain_points(cs.space_chain(), tol)
    step = cs.tooth_space_angle
    out = []
    for k in range(cs.z2):
        c, s = math.cos(k * step), math.sin(k * step)
        out.append(np.column_stack([one[:, 0] * c + one[:, 1] * s,
                                    -one[:, 0] * s + one[:, 1] * c]))
    return np.vstack(out)


def cs_local_outline(cs, tol: float, spaces: int = 1) -> np.ndarray:
    """Closed outline of the CS material around spaces ``-spaces .. spaces`` (S2 of space 0)."""
    one = chain_points(cs.space_chain(), tol)
    step = cs.tooth_space_angle
    parts = []
    for k in range(-spaces, spaces + 1):
        c, s = math.cos(k * step), math.sin(k * step)
        parts.append(np.column_stack([one[:, 0] * c + one[:, 1] * s,
                                      -one[:, 0] * s + one[:, 1] * c]))
    open_line = np.vstack(parts)
    R = cs.root_radius + 1.0
    g = np.linspace(np.arctan2(*open_line[-1]), np.arctan2(*open_line[0]), 64)
    return np.vstack([open_line, np.column_stack([R * np.sin(g), R * np.cos(g)])])


@dataclass
class MeshModels:
    fs_right: object
    fs_left: object
    cs_local: object             # the ring piece around spaces -1 .. 1, in the frame of space 0
    tol: float
    face_width: float
    n_faces: dict
    cs_local_outline: np.ndarray
    cs_ring_args: tuple
    fs_right_xy: np.ndarray = None
    fs_left_xy: np.ndarray = None
    _ring: object = None

    @property
    def cs(self):
        """The prism of the whole toothed ring (63,792 faces on the reference at the default
        chord), built on first use: only the reference method reads it."""
        if self._ring is None:
            self._ring = _extrude(*self.cs_ring_args)
            self.n_faces["cs_ring"] = len(self._ring.faces)
        return self._ring


def build_meshes(engine: ClearanceEngine, tol: float = DEFAULT_TOL,
                 face_width: float = 1.0, ring: bool = False) -> MeshModels:
    """FS half-tooth prisms (S1) and the CS prisms (S2), extruded over ``face_width``: the
    piece of the ring around spaces -1 .. 1 (what one placed tooth can reach) and, with
    ``ring``, the whole toothed ring (otherwise built on first use).

    The extrusion length does not change a prismatic verdict; a short one keeps the BVH
    boxes tight."""
    right = fs_half_tooth_outline(engine.profile, tol)
    left = right[::-1] * [-1.0, 1.0]
    R_out = engine.cs.root_radius + 1.0
    a = np.linspace(0, 2 * math.pi, 721)[:-1]
    outer = np.column_stack([R_out * np.sin(a), R_out * np.cos(a)])
    fr = _extrude(right, face_width)
    fl = _extrude(left, face_width)
    local_xy = cs_local_outline(engine.cs, tol)[::-1]
    local = _extrude(local_xy, face_width)
    ring_args = (outer, face_width, [cs_ring_outline(engine.cs, tol)])
    models = MeshModels(fr, fl, local, tol, face_width,
                        {"fs_half_tooth": len(fr.faces), "cs_piece": len(local.faces)},
                        local_xy, ring_args, right, left)
    if ring:
        models.cs  # noqa: B018  (builds the ring now)
    return models


def _transform(psi: float, ox: float, oy: float, space_angle: float) -> np.ndarray:
    """4x4: S1 -> space frame (pose) -> global CS frame (clockwise by ``space_angle``)."""
    c, s = math.cos(psi), math.sin(psi)
    A = np.array([[c, s], [-s, c]])
    t = np.array([ox, oy])
    cg, sg = math.cos(space_angle), math.sin(space_angle)
    Rg = np.array([[cg, sg], [-sg, cg]])
    T = np.eye(4)
    T[:2, :2] = Rg @ A
    T[:2, 3] = Rg @ t
    return T


def _placements(engine: ClearanceEngine, angles, zone, teeth, theta):
    """The (tooth, WG angle) pairs of the engagement zone of the first major axis: their
    indices, reduced positions phi and CS spaces."""
    d = engine.design
    theta = wg_angles(d, angles) if theta is None else np.asarray(theta, float)
    teeth = np.arange(d.z1) if teeth is None else np.asarray(teeth)
    phi = tooth_phi(d, teeth, theta)
    period = engine.lobe_period
    lobe = np.floor(phi / period + 0.5)
    red = phi - lobe * period
    sel = (np.abs(red) <= zone) & (lobe % d.lobes == 0)
    ti, ai = np.nonzero(sel)
    spaces = (teeth[ti] + lobe[ti, ai] * (d.z2 - d.z1) // d.lobes) % d.z2
    return teeth, theta, ti, ai, red[ti, ai], spaces


def check_3d(engine: ClearanceEngine, angles: int = 181, zone: float | None = None,
             tol: float = DEFAULT_TOL, teeth=None, theta=None, progress=None,
             models: MeshModels | None = None, method: str = "local") -> dict:
    """3D verdicts for the FS teeth in the engagement zone of the major axis at ``-theta``.

    ``zone``: largest ``|phi|`` (rad) checked (default: where the FS tip circle reaches the CS
    tip circle). Only the lobe of the first major axis is checked (the other lobes are its
    copies by the WG symmetry). Returns per pair the 3D and 2D clearance of both flanks (mm)
    and the disagreements.

    ``method``: "local" (default) tests each placed half-tooth against the piece of the ring
    around its own CS space, in the frame of that space (the ring is the same in every space
    frame, and a placed tooth reaches no further than its neighbour spaces), with the fcl
    objects built once; "ring" is the reference: the whole ring in the global frame, through
    trimesh's collision manager, and trimesh's signed distance for the depth. Both give the
    same verdicts, distances and depths (tested)."""
    import trimesh  # noqa: F401  (fails early with a clear ImportError)

    if method not in ("local", "ring"):
        raise ValueError(f"method {method!r}: 'local' or 'ring'")
    t0 = time.perf_counter()
    models = models or build_meshes(engine, tol, ring=method == "ring")
    t_mesh = time.perf_counter() - t0
    if zone is None:
        zone = engagement_zone(engine)
    teeth, theta, ti, ai, red_s, spaces = _placements(engine, angles, zone, teeth, theta)
    c_right, c_left = engine.clearance(red_s)
    pose = engine.poses(red_s)
    nq = len(red_s)
    if method == "ring":
        c3, collide, fcl_depth = _pairs_ring(engine, models, pose, spaces, progress, red_s)
    else:
        c3, collide, fcl_depth = _pairs_local(engine, models, pose, progress, red_s)
    band = 2 * tol
    c2 = np.stack([c_right, c_left], axis=1)
    verdict_2d = c2 < 0
    verdict_3d = collide
    differ = verdict_2d != verdict_3d
    explained = differ & (np.abs(c2) <= band)
    dev = np.abs(c3 - c2)
    clear = ~collide & (c2 >= 0)
    rows = []
    for k, j in zip(*np.nonzero(differ | (dev > band + 1e-9) & clear)):
        rows.append({"tooth": int(teeth[ti[k]]), "theta": float(theta[ai[k]]),
                     "phi": float(red_s[k]), "flank": "right" if j == 0 else "left",
                     "clearance_2d": float(c2[k, j]), "clearance_3d": float(c3[k, j]),
                     "why": ("tessellation: |c_2D| within the chord band 2 tol"
                             if explained[k, j] else "unexplained")})
    unexplained = int(sum(r["why"] == "unexplained" for r in rows))
    n_differ, n_band = int(differ.sum()), int(explained.sum())
    text = (f"the 3D verdict equals the exact 2D engine's at {2 * nq - n_differ} of {2 * nq} "
            f"flank placements")
    if n_band:
        text += (f"; at the other {n_band} the exact clearance lies within the chord band "
                 f"(|c_2D| <= {band * 1e3:.3g} um), where the tessellated outlines may decide "
                 f"either way")
    if unexplained:
        text += f"; {unexplained} disagreements are not explained by the tessellation"
    return {
        "tolerance": tol, "band": band, "zone_phi": zone, "pairs": int(nq),
        "agreement": text,
        "method": method, "faces": dict(models.n_faces), "mesh_time_s": t_mesh,
        "time_s": time.perf_counter() - t0,
        "tooth": teeth[ti], "theta": theta[ai], "phi": red_s,
        "clearance_2d": c2, "clearance_3d": c3, "fcl_contact_depth": fcl_depth,
        "max_clear_deviation": float(dev[clear].max()) if clear.any() else 0.0,
        "collisions_3d": int(verdict_3d.sum()), "collide_3d": collide, "interferences_2d": int(verdict_2d.sum()),
        "disagreements": rows,
        "unexplained": unexplained,
    }


def _pairs_ring(engine, models, pose, spaces, progress, phi):
    """The reference method: every placed half-tooth against the whole ring."""
    from trimesh.collision import CollisionManager

    manager = CollisionManager()
    manager.add_object("cs", models.cs)
    nq = len(spaces)
    c3 = np.empty((nq, 2))
    fcl_depth = np.zeros((nq, 2))
    collide = np.zeros((nq, 2), bool)
    for k in range(nq):
        T = _transform(pose.psi[k], pose.o2[0, k], pose.o2[1, k],
                       spaces[k] * engine.cs.tooth_space_angle)
        halves = tuple(_extrude(xy, models.face_width)
                       for xy in _side_outlines(engine, float(phi[k]), models.tol))
        for j, mesh in enumerate(halves):
            # fcl's BVH distance is exact for clear meshes and 0 for meshes in collision
            dist = manager.min_distance_single(mesh, transform=T)
            if dist > 0:
                c3[k, j] = dist
                continue
            hit, contacts = manager.in_collision_single(mesh, transform=T, return_data=True)
            if hit:
                collide[k, j] = True
                fcl_depth[k, j] = max((c.depth for c in contacts), default=0.0)
                # depth against the same ring piece in the space frame (a small mesh)
                Tl = _transform(pose.psi[k], pose.o2[0, k], pose.o2[1, k], 0.0)
                c3[k, j] = -_vertex_depth(models.cs_local, mesh, Tl)
            else:
                c3[k, j] = dist
        if progress and (k + 1) % 500 == 0:
            progress(f"  3D check: {k + 1}/{nq} tooth placements")
    return c3, collide, fcl_depth


def _bvh(mesh):
    """fcl's BVH of the lateral faces of a prism along z. The caps of the half-tooth and of the
    ring piece lie in the same two planes (z = 0 and the face width; every placement is a
    motion in the plane), so the distance of two such prisms and any crossing of them are found
    on their lateral faces; the cap triangles (long slivers across the whole outline, whose
    bounding volumes overlap everywhere) would only slow the traversal down, about 14 times on
    the reference."""
    import fcl

    faces = mesh.faces[np.abs(mesh.face_normals[:, 2]) < 0.5]
    m = fcl.BVHModel()
    m.beginModel(len(mesh.vertices), len(faces))
    m.addSubModel(np.asarray(mesh.vertices, float), np.asarray(faces, np.int32))
    m.endModel()
    return m


def _lateral_bvh(xy: np.ndarray, height: float):
    """fcl's BVH of the lateral faces of the prism of the closed outline ``xy`` (two triangles
    per chord; see :func:`_bvh` for why the caps are left out)."""
    import fcl

    n = len(xy)
    verts = np.zeros((2 * n, 3))
    verts[:n, :2] = xy
    verts[n:, :2] = xy
    verts[n:, 2] = height
    i = np.arange(n)
    j = (i + 1) % n
    tris = np.concatenate([np.stack([i, j, n + i], 1), np.stack([j, n + j, n + i], 1)])
    m = fcl.BVHModel()
    m.beginModel(2 * n, 2 * n)
    m.addSubModel(verts, tris.astype(np.int32))
    m.endModel()
    return m


def _pairs_local(engine, models, pose, progress, phi):
    """Each placed half-tooth against the ring piece in the frame of its own space, the fcl
    objects built once. Where the engine models the rim between the teeth per pose, the
    part of the half-tooth beyond the root point D (:func:`_rim_parts`: a dozen chords that
    change with every placement) is tested beside the fixed part by the same chord geometry in
    the plane (GEOS: for two prisms of equal height the distance and the crossing of their
    lateral faces), all placements at once."""
    import fcl

    cs_obj = fcl.CollisionObject(_bvh(models.cs_local), fcl.Transform())
    nq = len(pose.psi)
    a_r, b_r, a_l, b_l = _rim_parts(engine, phi, models.tol)
    fixed = [fcl.CollisionObject(_lateral_bvh(xy, models.face_width), fcl.Transform())
             for xy in (a_r, a_l)]
    fixed_xy = (a_r, a_l)
    b_dist, b_hit = _rim_part_clearance(models, pose, (b_r, b_l))
    c3 = np.empty((nq, 2))
    fcl_depth = np.zeros((nq, 2))
    collide = np.zeros((nq, 2), bool)
    hits = []
    request = fcl.DistanceRequest(enable_signed_distance=True)
    creq = fcl.CollisionRequest(num_max_contacts=100000, enable_contact=True)
    for k in range(nq):
        T = _transform(pose.psi[k], pose.o2[0, k], pose.o2[1, k], 0.0)
        tf = fcl.Transform(T[:3, :3], T[:3, 3])
        for j, obj in enumerate(fixed):
            obj.setTransform(tf)
            # fcl's BVH distance is exact for clear meshes and 0 for meshes in collision
            dist = min(fcl.distance(obj, cs_obj, request, fcl.DistanceResult()), b_dist[k, j])
            c3[k, j] = dist
            if dist > 0:
                continue
            res = fcl.CollisionResult()
            if fcl.collide(obj, cs_obj, creq, res):
                collide[k, j] = True
                fcl_depth[k, j] = max((c.penetration_depth for c in res.contacts), default=0.0)
            if b_hit[k, j]:
                collide[k, j] = True
            if collide[k, j]:
                pts = np.vstack([fixed_xy[j], (b_r, b_l)[j][k]])
                hits.append((k, j, T, pts))
        if progress and (k + 1) % 500 == 0:
            progress(f"  3D check: {k + 1}/{nq} tooth placements")
    if hits:
        depth = _vertex_depths_2d(models, hits)
        for (k, j, _, _), dep in zip(hits, depth):
            c3[k, j] = -dep
    return c3, collide, fcl_depth


def _rim_part_clearance(models, pose, parts):
    """Distance (mm, 0 when crossing) and crossing of each placed part B against the ring
    piece, per placement and flank, by GEOS over all placements at once."""
    import shapely

    poly = shapely.Polygon(models.cs_local_outline)
    ring = poly.exterior
    shapely.prepare(poly)
    nq = len(pose.psi)
    dist = np.empty((nq, 2))
    hit = np.zeros((nq, 2), bool)
    for j, b in enumerate(parts):
        x, y = s1_to_s2(b[..., 0], b[..., 1], pose.psi[:, None], pose.o2[0][:, None],
                        pose.o2[1][:, None])
        polys = shapely.polygons(np.stack([x, y], -1))
        hit[:, j] = shapely.intersects(poly, polys)
        dist[:, j] = np.where(hit[:, j], 0.0, shapely.distance(polys, ring))
    return dist, hit


def _vertex_depths_2d(models, hits) -> np.ndarray:
    """Per colliding placement: the deepest vertex of the placed half-tooth inside the ring
    piece (>= 0), mm. Both are prisms along z and the depths are far below half the prism
    height, so the signed distance of a vertex at mid-height is its signed 2D distance to the
    piece's outline (what :func:`_vertex_depth` gets from trimesh, which misses it by a few
    nanometres on the long thin side triangles)."""
    import shapely

    poly = shapely.Polygon(models.cs_local_outline)
    ring = poly.exterior
    shapely.prepare(poly)
    shapely.prepare(ring)
    out = np.zeros(len(hits))
    for n, (k, j, T, xy0) in enumerate(hits):
        xy = xy0 @ T[:2, :2].T + T[:2, 3]
        inside = shapely.contains_xy(poly, xy[:, 0], xy[:, 1])
        if inside.any():
            out[n] = float(shapely.distance(shapely.points(xy[inside]), ring).max())
    return out


def _vertex_depth(cs_mesh, mesh, T) -> float:
    """Deepest vertex of the placed mesh inside ``cs_mesh`` (>= 0), mm, by trimesh's signed
    distance. Both are prisms along z, so the vertices of one end are taken at mid-height
    (off the caps, where the sign would be ambiguous)."""
    from trimesh.proximity import signed_distance

    v = mesh.vertices[np.isclose(mesh.vertices[:, 2], 0.0)] @ T[:3, :3].T + T[:3, 3]
    v[:, 2] = 0.5 * float(np.ptp(cs_mesh.vertices[:, 2]))
    sd = signed_distance(cs_mesh, v)
    return float(max(sd.max(), 0.0))


def engagement_zone(engine: ClearanceEngine) -> float:
    """Largest |phi| at which the FS tip corner reaches the CS tip circle (plus a margin)."""
    phi = np.linspace(0, engine.lobe_period / 2, 721)
    pose = engine.poses(phi)
    tip = pose.place(np.array([engine.profile.A]))[0]
    r = np.hypot(tip[:, 0], tip[:, 1])
    inside = phi[r >= engine.cs.tip_radius]
    return float(min(inside.max() + 0.05, engine.lobe_period / 2)) if inside.size else 0.0

