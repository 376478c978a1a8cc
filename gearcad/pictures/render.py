"""``gearcad render MESH PNG``: a shaded picture of an STL (trimesh + matplotlib, no GPU).

For documentation and quick looks: faces are lit by one directional light and drawn with
matplotlib's painter's algorithm, so a mesh of a few hundred thousand triangles takes seconds.
"""

from __future__ import annotations

import numpy as np

from gearcad.pictures.figures import save_figure


COLOURS = ((0.72, 0.74, 0.78), (0.85, 0.62, 0.35), (0.45, 0.62, 0.85), (0.6, 0.8, 0.55))


def render(paths, png, elev=28.0, azim=-60.0, title="") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import trimesh
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    light = np.array([0.4, -0.5, 0.8])
    light /= np.linalg.norm(light)
    for k, path in enumerate(paths):
        mesh = trimesh.load(path, force="mesh")
        shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
        base = np.array(COLOURS[k % len(COLOURS)])
        col = np.clip(shade[:, None] * base, 0, 1)
        ax.add_collection3d(Poly3DCollection(mesh.triangles, facecolors=col, linewidths=0))
        lo, hi = np.minimum(lo, mesh.bounds[0]), np.maximum(hi, mesh.bounds[1])
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1), zoom=1.6)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    save_figure(fig, png, dpi=120)
