"""The assembly as it runs, over one lobe of the WG turn, as a scene for a viewer
(``check/assembly.glb``, written by :func:`gearcad.pictures.gltf.write_glb`).

Everything comes from what the mesh check of the built parts used: the section polylines of the
built flexspline and circular spline (:func:`gearcad.checks.parts_check.part_sections`), the
deformation field of each section (:class:`gearcad.checks.parts_check.FSField`, coning
included) and the part dimensions of the design.

- **Circular spline**: one pitch of its section (space 0, from the check's CS polyline)
  extruded over its face width out to its outer diameter; ``z2`` static nodes share that mesh,
  turned by whole CS pitches.
- **Flexspline**: one pitch (tooth 0 with the rim to half a pitch on each side, from the check's
  FS section polylines lofted over the face width, the bore, and the thin wall up to the
  diaphragm) shared by ``z1`` nodes. Each node carries the exact pose of its tooth: at every
  keyframe and in every section of the check the tooth's origin and orientation on the deformed
  neutral curve (the displacement of the neutral curve at the tooth axis and the rotation of its
  normal), the section's ``w0`` from the coning model. The coning along z is folded into one
  rigid pose per node: the in-plane origin is fitted linearly in z over the sections and
  becomes a tilt of the node (its axis along ``(d o / d z, 1)``), the orientation is the fitted
  one at the middle of the sections. What the rigid pose leaves out (the twist of the
  orientation along z, the bending of the rim within the pitch) is measured against the exact
  per-vertex field of the check at every keyframe (:data:`residual` of the result).
- **Diaphragm and hub**: a ring turning with the flexspline (the output), round as manufactured
  (the coning model's deformation vanishes there), without bolt holes.
- **Wave generator**: the cam and the bearing ring (the deformed neutral curve offset inward),
  one node turning with the WG.

Keyframes: WG angles ``theta = k (2 pi / n) / K`` for ``k = 0 .. K``. At ``theta = 2 pi / n``
the flexspline has turned ``(z2 - z1) / (n z1)`` of a turn (one FS pitch where ``z2 - z1 =
n``), so the last keyframe shows the first with the teeth one place on: the animation loops.
Lengths mm, angles rad, the frame z-up (the gear axis); the glTF writer turns it y-up, metres.
"""

from __future__ import annotations

import math

import numpy as np

#: keyframes over one lobe of the WG turn, per CS tooth pitch the WG passes
KEYS_PER_PITCH = 2
#: seconds the animation takes over one lobe
DURATION = 6.0
#: mm: how far the meshes' outlines may lie from the check's section polylines
CHORD = 5e-4
#: points around the cam and bearing ring, and around the diaphragm and hub
WG_POINTS = 720
BODY_POINTS = 320
#: colours (linear RGBA), as the parts' STEP colours
COLOURS = {"circular_spline": (0.45, 0.47, 0.52, 1.0), "flexspline": (0.55, 0.68, 0.86, 1.0),
           "wave_generator_cam": (0.86, 0.52, 0.20, 1.0),
           "wave_generator_bearing": (0.70, 0.70, 0.66, 1.0)}


# ---------------------------------------------------------------------------------------------
# small mesh builders (positions (V, 3), triangles (T, 3))


def _loft(rows: np.ndarray, closed: bool = False) -> np.ndarray:
    """Triangles between consecutive rows of points (R, N, 3) laid out row by row."""
    R, N = rows.shape[:2]
    j = np.arange(N if closed else N - 1)
    jn = (j + 1) % N
    tris = []
    for r in range(R - 1):
        a, b = r * N + j, r * N + jn
        c, d = (r + 1) * N + jn, (r + 1) * N + j
        tris.append(np.stack([a, b, c], -1))
        tris.append(np.stack([a, c, d], -1))
    return np.vstack(tris)


class _Mesh:
    def __init__(self):
        self.pos, self.tri, self.n = [], [], 0

    def add(self, rows: np.ndarray, closed: bool = False):
        rows = np.asarray(rows, float)
        self.tri.append(_loft(rows, closed) + self.n)
        self.pos.append(rows.reshape(-1, 3))
        self.n += rows.shape[0] * rows.shape[1]

    def arrays(self):
        return (np.vstack(self.pos).astype(np.float32), np.vstack(self.tri).astype(np.uint32))


def _at(xy: np.ndarray, z: float) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z)])


def _band(mesh: _Mesh, outer: np.ndarray, inner: np.ndarray, z0: float, z1: float,
          closed: bool):
    """A prism between two curves of equal point count: outer and inner walls, both caps."""
    mesh.add(np.stack([_at(outer, z0), _at(outer, z1)]), closed)
    mesh.add(np.stack([_at(inner, z0), _at(inner, z1)]), closed)
    mesh.add(np.stack([_at(outer, z0), _at(inner, z0)]), closed)
    mesh.add(np.stack([_at(outer, z1), _at(inner, z1)]), closed)


def _circle(r: float, g: np.ndarray, centre=(0.0, 0.0)) -> np.ndarray:
    return np.column_stack([centre[0] + r * np.sin(g), centre[1] + r * np.cos(g)])


def resample(line: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along a polyline, evenly by arc length, both ends kept."""
    seg = np.hypot(*np.diff(line, axis=0).T)
    s = np.r_[0.0, np.cumsum(seg)]
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, line[:, 0]), np.interp(u, s, line[:, 1])])


# ---------------------------------------------------------------------------------------------
# the meshes


def simplify(line: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the vertices of a polyline that keep it within ``tol`` of itself
    (Douglas-Peucker), both ends included."""
    keep = np.zeros(len(line), bool)
    keep[[0, -1]] = True
    stack = [(0, len(line) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = line[i], line[j]
        d = b - a
        L = math.hypot(d[0], d[1])
        p = line[i + 1:j] - a
        dist = (np.abs(d[0] * p[:, 1] - d[1] * p[:, 0]) / L if L > 0
                else np.hypot(p[:, 0], p[:, 1]))
        k = int(np.argmax(dist))
        if dist[k] > tol:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return np.flatnonzero(keep)


def _arc_param(line: np.ndarray) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(line, axis=0).T))]
    return s / s[-1]


def _at_param(line: np.ndarray, u: np.ndarray) -> np.ndarray:
    s = _arc_param(line)
    return np.column_stack([np.interp(u, s, line[:, 0]), np.interp(u, s, line[:, 1])])


def fs_outlines(lines: list[np.ndarray], axes: list[int], tol: float = CHORD) -> list:
    """The FS section polylines (S1 of tooth 0, from the right end M to the left end M') with
    one layout for all sections, so that they can be lofted: each half (end to axis) at the
    union, over the sections, of the arc-length positions of the vertices that keep that
    section within ``tol`` of itself (:func:`simplify`; its corners among them)."""
    halves = [[ln[:ax + 1] for ln, ax in zip(lines, axes)],
              [ln[ax:] for ln, ax in zip(lines, axes)]]
    out = [[] for _ in lines]
    for h, parts in enumerate(halves):
        u = np.unique(np.concatenate([_arc_param(p)[simplify(p, tol)] for p in parts]))
        u = u[np.r_[True, np.diff(u) > 1e-9]]
        for k, p in enumerate(parts):
            pts = _at_param(p, u)
            out[k].append(pts if h == 0 else pts[1:])
    return [np.vstack(o) for o in out]


def fs_pitch_mesh(outlines: list[np.ndarray], zs: list[float], dims, r_m: float, z1: int):
    """One FS pitch in S1 of tooth 0 (x1, y1, z): the toothed outer surface lofted through the
    section outlines (held to the ends of the face width), the front face, the bore and the
    wall (outer radius ``r_wall_outer``) up to the diaphragm."""
    f = dims
    b = f.face_width
    z_top = f.length - f.diaphragm_thickness
    rows = [outlines[0]] + list(outlines) + [outlines[-1]]
    z_rows = [0.0] + [min(max(z, 0.0), b) for z in zs] + [b]
    m = _Mesh()
    m.add(np.stack([_at(o, z) for o, z in zip(rows, z_rows)]))
    # the bore and the wall's outer side below the outline points, at their polar angles
    centre = (0.0, -r_m)
    g = np.arctan2(outlines[0][:, 0], outlines[0][:, 1] + r_m)
    bore = _circle(f.r_bore, g, centre)
    m.add(np.stack([_at(outlines[0], 0.0), _at(bore, 0.0)]))              # front face
    m.add(np.stack([_at(bore, 0.0), _at(bore, z_top)]))                   # bore
    if z_top > b:
        wall = _circle(min(f.r_wall_outer, f.r_root), g, centre)
        m.add(np.stack([_at(outlines[-1], b), _at(wall, b)]))             # step at z = b
        m.add(np.stack([_at(wall, b), _at(wall, z_top)]))                 # wall
        m.add(np.stack([_at(wall, z_top), _at(bore, z_top)]))
    return m.arrays()


def fs_body_mesh(dims):
    """The diaphragm and the hub as rings about the axis (no fillets, no bolt holes)."""
    f = dims
    L, td, th = f.length, f.diaphragm_thickness, f.hub_thickness
    rhb, rh = f.hub_bore_diameter / 2, f.hub_diameter / 2
    g = np.linspace(0.0, 2 * math.pi, BODY_POINTS, endpoint=False)
    m = _Mesh()
    lo, hi = min(rhb, f.r_bore), max(rhb, f.r_wall_outer)
    _band(m, _circle(hi, g), _circle(lo, g), L - td, L, True)
    lo, hi = min(rhb, rh), max(rhb, rh)
    if hi > lo and th > td:
        _band(m, _circle(hi, g), _circle(lo, g), L - th, L, True)
    return m.arrays()


def cs_pitch_mesh(line: np.ndarray, dims, z2: int):
    """One CS pitch (space 0, centred on +y) from the check's CS polyline, extruded over the
    CS face width out to its outer diameter."""
    from gearcad.checks import part_sections as PS

    c = dims
    window = PS.clip_window(line, math.pi / z2)
    inner = window[simplify(window, CHORD)]
    n = len(inner)
    g = np.linspace(-math.pi / z2, math.pi / z2, n)
    m = _Mesh()
    _band(m, _circle(c.outer_diameter / 2, g), inner, 0.0, c.face_width, False)
    return m.arrays()


def wg_meshes(model, dims) -> dict:
    """The cam (bore to the cam surface) and the bearing ring (the cam surface to the FS
    bore), major axis along +y."""
    from gearcad.solids.outline import offset_curve

    w = dims
    g = np.linspace(0.0, 2 * math.pi, WG_POINTS, endpoint=False)
    cam = offset_curve(model, w.cam_offset)[0](g)
    out = {}
    m = _Mesh()
    _band(m, cam, _circle(w.bore_diameter / 2, g), 0.0, w.width, True)
    out["wave_generator_cam"] = m.arrays()
    if w.bearing_ring:
        m = _Mesh()
        _band(m, offset_curve(model, w.offset_fs_bore)[0](g), cam, 0.0, w.width, True)
        out["wave_generator_bearing"] = m.arrays()
    return out


# ---------------------------------------------------------------------------------------------
# the poses


def quat_z(a) -> np.ndarray:
    """Quaternions (x, y, z, w) of counter-clockwise rotations by ``a`` about +z."""
    a = np.asarray(a, float)
    return np.stack([np.zeros_like(a), np.zeros_like(a), np.sin(a / 2), np.cos(a / 2)], -1)


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products ``p q`` of quaternions (x, y, z, w)."""
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack([pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw,
                     pw * qw - px * qx - py * qy - pz * qz], -1)


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (x, y, z, w)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)],
                    -2)


def rigid_pose(psi: np.ndarray, o: np.ndarray, zs: np.ndarray):
    """The rigid 3D pose that folds per-section poses into one (module docstring). ``psi``
    (S, ...) orientations (clockwise, as the tooth frame's), ``o`` (S, ..., 2) origins, ``zs``
    (S,) the sections' z. Returns (quaternion (..., 4), translation (..., 3), z_c): a point
    ``(x1, y1, z)`` of the tooth frame goes to ``R (x1, y1, z) + t``."""
    zs = np.asarray(zs, float)
    z_c = float(zs.mean())
    if len(zs) > 1:
        dz = zs - z_c
        w = dz / float(dz @ dz)
        grad = np.tensordot(w, o, axes=(0, 0))                       # (..., 2)
        psi_c = psi.mean(axis=0)
    else:
        grad = np.zeros_like(o[0])
        psi_c = psi[0]
    o_c = o.mean(axis=0)
    qz = quat_z(-psi_c)                      # the tooth frame turns clockwise by psi
    n = np.concatenate([grad, np.ones(grad.shape[:-1] + (1,))], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    # the least rotation taking +z to n: axis e_z x n, half angle from cos = n_z
    axis = np.stack([-n[..., 1], n[..., 0], np.zeros_like(n[..., 0])], -1)
    s = np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.arccos(np.clip(n[..., 2], -1.0, 1.0))
    unit = np.where(s > 0, axis / np.where(s > 0, s, 1.0), 0.0)
    qt = np.concatenate([unit * np.sin(half)[..., None], np.cos(half)[..., None]], -1)
    q = quat_mul(qt, qz)
    R = quat_matrix(q)
    t = np.concatenate([o_c, np.full(o_c.shape[:-1] + (1,), z_c)], -1) - R[..., :, 2] * z_c
    return q, t, z_c


def continuous(q: np.ndarray, axis: int = -2) -> np.ndarray:
    """Quaternions with the sign of each chosen so that neighbours along ``axis`` (the
    keyframes) lie on the same side: the shortest interpolation between them."""
    q = np.moveaxis(np.array(q), axis, 0)
    for k in range(1, len(q)):
        flip = np.sum(q[k] * q[k - 1], axis=-1) < 0
        q[k][flip] *= -1
    return np.moveaxis(q, 0, axis)


def reduced(design, tooth, theta):
    """Tooth ``tooth`` at WG angle ``theta`` as the check has it: its position on the lobe
    ``phi`` (``2 pi i / z1 + (z2 / z1) theta`` reduced to ``[-pi/n, pi/n)``) in the frame of
    the CS space it meets, and the angle ``turn`` (clockwise) of that space in the CS frame."""
    z1, z2, n = design.z1, design.z2, design.lobes
    lobe = 2 * math.pi / n
    phi = 2 * math.pi * np.asarray(tooth, float) / z1 + (z2 / z1) * np.asarray(theta, float)
    j = np.floor((phi + lobe / 2) / lobe)
    return phi - j * lobe, 2 * math.pi * (np.asarray(tooth, float) + j * (z2 - z1) / n) / z2


def _place_global(fld, phi: np.ndarray, turn: np.ndarray):
    """The tooth's section vertices placed by the check's field at the reduced positions
    ``phi`` in the frame of their CS space, turned by ``turn`` into the CS frame,
    (B, n, 2)."""
    from gearcad.core.geometry2d import rotate

    placed = fld.place(np.ravel(phi))                                  # (B, n, 2)
    x, y = rotate(placed[..., 0], placed[..., 1], np.ravel(turn)[:, None])
    return np.stack([x, y], -1)


def _apply(q, t, pts3):
    """Points (B, n, 3) under poses (B, 4), (B, 3)."""
    R = quat_matrix(q)
    return np.einsum("bij,bnj->bni", R, pts3) + t[:, None, :]


def motion(analysis, sec, pc, keys_per_pitch: int = KEYS_PER_PITCH) -> dict:
    """The scene of the assembly as it runs (module docstring), as plain arrays: ``times``
    (K+1,), ``meshes`` {name: (positions, triangles)}, ``fs_rotation`` (z1, K+1, 4),
    ``fs_translation`` (z1, K+1, 3), ``wg_rotation`` and ``fs_body_rotation`` (K+1, 4),
    ``cs_rotation`` (z2, 4), ``theta`` (K+1,) and ``residual`` (mm: the rigid pose against
    the check's exact per-vertex field, in the plane of each section, teeth and rim apart;
    along z; the linear interpolation halfway between keyframes; and ``wrap``, the step a
    tooth takes at the minor axis, where the check's pose passes to the next CS space)."""
    from gearcad.checks.parts_check import FSField
    from gearcad.solids.dims import part_dims

    d, prof = analysis.design, analysis.profile
    dims = part_dims(d, analysis)
    z1, z2, n = d.z1, d.z2, d.lobes
    K = keys_per_pitch * z2 // n if (z2 % n == 0) else keys_per_pitch * z2
    theta = np.linspace(0.0, 2 * math.pi / n, K + 1)
    zs = np.asarray([sec.front + z for z in sec.z])
    fields = [FSField(d, prof, float(f), line) for f, line in zip(pc.factors, sec.fs)]

    def poses(th):
        phi, turn = reduced(d, np.arange(z1)[:, None], th[None, :])
        psi, o = [], []
        for fld in fields:
            p = fld.poses(phi.ravel())
            gpsi = p.psi.reshape(phi.shape) + turn
            ox, oy = p.o2[0].reshape(phi.shape), p.o2[1].reshape(phi.shape)
            c, s = np.cos(turn), np.sin(turn)
            psi.append(gpsi)
            o.append(np.stack([ox * c + oy * s, -ox * s + oy * c], -1))
        return rigid_pose(np.array(psi), np.array(o), zs)

    q, t, z_c = poses(theta)
    q = continuous(q)

    # the rigid pose against the exact field, tooth 0 at every keyframe and halfway between
    res = {"teeth": 0.0, "rim": 0.0, "along_z": 0.0, "interpolation": 0.0, "wrap": 0.0}
    # where tooth 0 passes the minor axis (the lobe's end) its pose is taken in the next CS
    # space, as the check takes it: the two differ by the neutral curve's length mismatch
    wrap = np.diff(reduced(d, 0, theta)[1]) != 0
    half = 0.5 * (theta[:-1] + theta[1:])
    qh, th_, _ = poses(half)
    for s, fld in enumerate(fields):
        line = fld.line
        pts = np.broadcast_to(_at(line, zs[s]), (K + 1,) + (len(line), 3))
        exact = _place_global(fld, *reduced(d, 0, theta))
        rigid = _apply(q[0], t[0], pts)
        dxy = np.hypot(*(rigid[..., :2] - exact).transpose(2, 0, 1))
        res["teeth"] = max(res["teeth"], float(dxy[:, ~fld.rim].max()))
        if fld.rim.any():
            res["rim"] = max(res["rim"], float(dxy[:, fld.rim].max()))
        res["along_z"] = max(res["along_z"], float(np.abs(rigid[..., 2] - zs[s]).max()))
        # halfway: the exact rigid pose against the interpolation of the two keyframes
        ph = pts[:-1]
        mid = _apply(qh[0], th_[0], ph)
        qi = q[0, :-1] + q[0, 1:]
        qi /= np.linalg.norm(qi, axis=-1, keepdims=True)      # slerp at one half
        lin = _apply(qi, 0.5 * (t[0, :-1] + t[0, 1:]), ph)
        err = np.linalg.norm(mid - lin, axis=-1).max(axis=-1)
        res["interpolation"] = max(res["interpolation"], float(err[~wrap].max()))
        if wrap.any():
            res["wrap"] = max(res["wrap"], float(err[wrap].max()))

    mid = len(fields) // 2
    outlines = fs_outlines([fld.line for fld in fields], [fld.axis for fld in fields])
    meshes = {"flexspline_pitch": fs_pitch_mesh(outlines, list(zs), dims.flexspline, d.r_m, z1),
              "flexspline_body": fs_body_mesh(dims.flexspline),
              "circular_spline_pitch": cs_pitch_mesh(np.asarray(sec.cs[mid], float),
                                                     dims.circular_spline, z2)}
    meshes.update(wg_meshes(analysis.kinematics.model, dims.wave_generator))
    fs_turn = (z2 - z1) / z1 * theta                # clockwise, with the output
    return {"name": d.name, "times": theta / theta[-1] * DURATION, "theta": theta,
            "meshes": meshes, "fs_rotation": q, "fs_translation": t,
            "fs_body_rotation": quat_z(-fs_turn), "wg_rotation": quat_z(theta),
            "cs_rotation": quat_z(-2 * math.pi * np.arange(z2) / z2),
            "sections_z": zs, "z_c": z_c, "residual": res,
            "colours": dict(COLOURS)}


def scene(m: dict) -> dict:
    """The keywords of :func:`gearcad.pictures.gltf.write_glb` for the motion ``m``."""
    col = m["colours"]
    mesh_names = list(m["meshes"])
    colour = {"flexspline_pitch": col["flexspline"], "flexspline_body": col["flexspline"],
              "circular_spline_pitch": col["circular_spline"],
              "wave_generator_cam": col["wave_generator_cam"],
              "wave_generator_bearing": col["wave_generator_bearing"]}
    meshes = [{"name": k, "positions": m["meshes"][k][0], "indices": m["meshes"][k][1],
               "color": colour[k]} for k in mesh_names]
    idx = {k: i for i, k in enumerate(mesh_names)}
    nodes, channels = [], []
    for j, q in enumerate(m["cs_rotation"]):
        nodes.append({"name": f"circular_spline_{j}", "mesh": idx["circular_spline_pitch"],
                      "rotation": q})
    for i in range(len(m["fs_rotation"])):
        nodes.append({"name": f"flexspline_tooth_{i}", "mesh": idx["flexspline_pitch"],
                      "rotation": m["fs_rotation"][i, 0],
                      "translation": m["fs_translation"][i, 0]})
        channels.append((len(nodes) - 1, "translation", m["fs_translation"][i]))
        channels.append((len(nodes) - 1, "rotation", m["fs_rotation"][i]))
    nodes.append({"name": "flexspline_body", "mesh": idx["flexspline_body"],
                  "rotation": m["fs_body_rotation"][0]})
    channels.append((len(nodes) - 1, "rotation", m["fs_body_rotation"]))
    for k in ("wave_generator_cam", "wave_generator_bearing"):
        if k in idx:
            nodes.append({"name": k, "mesh": idx[k], "rotation": m["wg_rotation"][0]})
            channels.append((len(nodes) - 1, "rotation", m["wg_rotation"]))
    return {"meshes": meshes, "nodes": nodes,
            "animation": {"name": "one lobe of the WG turn", "times": m["times"],
                          "channels": channels},
            "root_name": m["name"]}
