"""``gearcad render MESH... --png PATH``: a CAD-like picture of meshes (trimesh + matplotlib, no
GPU).

Orthographic view; every face shaded flat by one directional light, with the shade of each
planar region taken once for the whole region (so large flat faces carry no streaks); long
triangles split so the painter's algorithm orders them correctly; edges drawn where faces meet
at more than ``edge_angle``; a scale bar in the view plane. ``window`` frames a close-up (for
example the teeth in mesh at the major axis, looking along the axis). Meshes: STL, or glTF /
GLB scenes (each part of a scene in its own colour; glTF lengths are metres and are shown in
mm).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcad.pictures.figures import save_figure

COLOURS = ((0.74, 0.76, 0.80), (0.42, 0.45, 0.52), (0.88, 0.60, 0.28), (0.50, 0.66, 0.86),
           (0.60, 0.80, 0.55))


def _colour(geom):
    mat = getattr(getattr(geom, "visual", None), "material", None)
    c = getattr(mat, "baseColorFactor", None)
    if c is None:
        return None
    # glTF base colours are linear; the picture is sRGB
    return tuple((float(x) / 255.0) ** (1 / 2.2) for x in np.asarray(c)[:3])


def load_meshes(paths) -> list[tuple[str, object, tuple | None]]:
    """(name, trimesh.Trimesh in mm, colour or None) for every part in ``paths``: STL files
    one each; a glTF/GLB scene (one node per B-rep face) grouped back into its parts, with
    the parts' colours."""
    import trimesh

    out = []
    for path in paths:
        path = Path(path)
        obj = trimesh.load(path)
        if not isinstance(obj, trimesh.Scene):
            out.append((path.stem, obj, None))
            continue
        gltf = path.suffix.lower() in (".glb", ".gltf")
        groups: dict[str, list] = {}
        for name, geom in zip(obj.graph.nodes_geometry, obj.dump()):
            base, _, tail = str(name).rpartition("_")
            groups.setdefault(base if tail.isdigit() and base else str(name), []).append(geom)
        for name, geoms in groups.items():
            m = trimesh.util.concatenate(geoms)
            if gltf:
                # glTF is y-up in metres; the parts are z-up in mm
                m.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2,
                                                                          [1, 0, 0]))
                m.apply_scale(1e3)
            # geometry only (texture coordinates would keep the faces' vertices apart), the
            # faces joined again at their shared edges (float32 glTF: to 0.1 µm)
            m = trimesh.Trimesh(m.vertices, m.faces, process=False)
            m.merge_vertices(digits_vertex=4)
            out.append((name, m, _colour(geoms[0])))
    return out


def _clip(mesh, lo, hi):
    """Faces whose bounding box meets the box [lo, hi] (the close-up window)."""
    v = mesh.vertices[mesh.faces]
    inside = np.all((v.min(axis=1) <= hi) & (v.max(axis=1) >= lo), axis=1)
    m = mesh.copy()
    m.update_faces(inside)
    m.remove_unreferenced_vertices()
    return m


def _split_long(mesh, max_edge: float):
    import trimesh

    if not len(mesh.faces):
        return mesh
    longest = mesh.edges_unique_length.max() if len(mesh.edges_unique) else 0.0
    if longest <= max_edge:
        return mesh
    # at most six halvings (64 times shorter; a triangle becomes at most 4096): the picture
    # needs ordered slivers, not a fine mesh
    max_edge = max(max_edge, longest / 64)
    v, f = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge, max_iter=8)
    return trimesh.Trimesh(v, f, process=False)


def _flat_shade(mesh, light) -> np.ndarray:
    """Per-face shade; faces of one planar region (trimesh facets) share the region's."""
    n = mesh.face_normals.copy()
    for facet, normal in zip(mesh.facets, mesh.facets_normal):
        n[facet] = normal
    return 0.4 + 0.6 * np.abs(n @ light)


def _feature_edges(mesh, angle: float, eye=None) -> np.ndarray:
    """Segments (K, 2, 3) where adjacent faces meet at more than ``angle`` rad; with ``eye``
    (the direction toward the viewer) only those beside a face turned toward the viewer."""
    sharp = mesh.face_adjacency_angles > angle
    if eye is not None:
        n = mesh.face_normals[mesh.face_adjacency]          # (P, 2, 3)
        sharp &= np.any(n @ np.asarray(eye) > 1e-6, axis=1)
    return mesh.vertices[mesh.face_adjacency_edges[sharp]]


def nice_length(span: float) -> float:
    """A round scale-bar length near a fifth of ``span``: 1, 2 or 5 times a power of ten."""
    target = span / 5
    k = 10 ** math.floor(math.log10(target))
    return max(m * k for m in (1, 2, 5) if m * k <= target)


def render(paths, png, elev=28.0, azim=-60.0, title="", window=None, edge_angle_deg=25.0,
           size=(8.0, 7.0), dpi=130) -> Path:
    """Render the meshes into ``png``. ``window``: (x, y, span) in mm, a close-up of the
    square ``span`` wide around (x, y), of what lies within ``span`` of the lowest face
    (z = 0: look at it from below, ``elev=-90``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    meshes = load_meshes(paths)
    lo_all = np.min([m.bounds[0] for _, m, _ in meshes], axis=0)
    hi_all = np.max([m.bounds[1] for _, m, _ in meshes], axis=0)
    if window is not None:
        # the square around (x, y), through the first ``span`` of depth from the face z = min
        x, y, w = window
        lo = np.array([x - w, y - w, lo_all[2] - 1])
        hi = np.array([x + w, y + w, lo_all[2] + w])
        meshes = [(n, _clip(m, lo, hi), c) for n, m, c in meshes]
        meshes = [(n, m, c) for n, m, c in meshes if len(m.faces)]
        if not meshes:
            raise ValueError(f"--window {x:g} {y:g} {w:g}: no mesh inside the window")
    fig = plt.figure(figsize=size)
    ax = fig.add_subplot(projection="3d", proj_type="ortho")
    e, a = math.radians(elev), math.radians(azim)
    right = np.array([-math.sin(a), math.cos(a), 0.0])
    eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    up = np.array([-math.sin(e) * math.cos(a), -math.sin(e) * math.sin(a), math.cos(e)])
    light = eye + 0.25 * up - 0.2 * right      # from the viewer, upper left
    light /= np.linalg.norm(light)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for _, m, _ in meshes:
        lo, hi = np.minimum(lo, m.bounds[0]), np.maximum(hi, m.bounds[1])
    span = float((hi - lo).max()) if window is None else float(window[2])
    # one collection for every face and edge of every part, so that the painter's algorithm
    # orders them all by depth; edges nudged toward the viewer to sort before their faces
    polys, face_col, edge_col, widths = [], [], [], []
    for k, (_, m, colour) in enumerate(meshes):
        edges = _feature_edges(m, math.radians(edge_angle_deg), eye) + 5e-4 * span * eye
        m = _split_long(m, span / 25)
        base = np.array(colour if colour is not None else COLOURS[k % len(COLOURS)])
        col = np.clip(_flat_shade(m, light)[:, None] * base, 0, 1)
        polys.extend(m.triangles)
        rgba = np.column_stack([col, np.ones(len(col))])
        face_col.extend(rgba)
        edge_col.extend(rgba)
        widths.extend([0.0] * len(col))
        polys.extend(edges)
        face_col.extend([(0, 0, 0, 0)] * len(edges))
        edge_col.extend([(0.08, 0.08, 0.1, 1.0)] * len(edges))
        widths.extend([0.5] * len(edges))
    ax.add_collection3d(Poly3DCollection(polys, facecolors=face_col, edgecolors=edge_col,
                                         linewidths=widths, antialiased=False),
                        axlim_clip=True)
    c, r = (lo + hi) / 2, span / 2
    if window is not None:
        c[:2] = window[:2]
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    if window is None:
        ax.set_zlim(c[2] - r, c[2] + r)
    else:
        ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1, 1, 1), zoom=1.25)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    fig.subplots_adjust(0, 0, 1, 0.95 if title else 1)
    _scale_bar(fig, ax, c, 2 * r, right)
    return save_figure(fig, png, dpi=dpi)


def _scale_bar(fig, ax, centre, span: float, right) -> None:
    """A bar of a round length in the lower left, measured along the screen's horizontal
    (not foreshortened in an orthographic view)."""
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d import proj3d

    fig.canvas.draw()
    L = nice_length(span)
    pts = [centre, centre + L * np.asarray(right)]
    xy = [ax.transData.transform(proj3d.proj_transform(*p, ax.get_proj())[:2]) for p in pts]
    px = float(np.hypot(*(xy[1] - xy[0])))
    to_fig = fig.transFigure.inverted()
    x0, y0 = to_fig.transform((fig.bbox.width * 0.06, fig.bbox.height * 0.05))
    x1, _ = to_fig.transform((fig.bbox.width * 0.06 + px, fig.bbox.height * 0.05))
    fig.add_artist(Line2D([x0, x1], [y0, y0], color="k", lw=3, solid_capstyle="butt",
                          transform=fig.transFigure))
    lab = f"{L:g} mm" if L >= 0.1 else f"{L * 1e3:g} \u00b5m"
    fig.text((x0 + x1) / 2, y0 + 0.01, lab, ha="center", va="bottom", fontsize=9)
