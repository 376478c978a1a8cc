"""Pictures of the mesh check of the built parts: the smallest clearance along the face width
(PNG) and the teeth in mesh over one lobe of the WG turn (animated GIF), both drawn from what
the check computed (matplotlib, Agg backend; pillow writes the GIF). Lengths in the data are mm
and angles rad; the pictures show µm and degrees."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcad.files import outputs

UM = 1e3
MU = "\u00b5m"


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def figure_sections(rows: list[dict], tolerance: float, band, title: str):
    """Smallest clearance per section against the position along the face width (z from the
    front, the open end of the cup): the 2D engine, the mesh check (with its band) and the
    tolerance line. Sections without a z (no mesh check) sit evenly from front to rear."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    n = len(rows)
    zs = [r["z"] if r.get("z") is not None else (k / (n - 1) if n > 1 else 0.5)
          for k, r in enumerate(rows)]
    known = all(r.get("z") is not None for r in rows)
    two = [(z, r["clearance_2d"] * UM) for z, r in zip(zs, rows) if r.get("clearance_2d") is not None]
    mesh = [(z, r["clearance_mesh"] * UM) for z, r in zip(zs, rows)
            if r.get("clearance_mesh") is not None]
    if mesh:
        x, y = np.array(mesh).T
        ax.plot(x, y, "o-", color="C0", lw=1.6, ms=6, label="mesh check of the built parts")
        if band:
            ax.fill_between(x, y - band * UM, y + band * UM, color="C0", alpha=0.2,
                            label=f"band \u00b1{band * UM:.3f} {MU}")
    if two:
        x, y = np.array(two).T
        ax.plot(x, y, "s--", color="C1", lw=1.2, ms=6, mfc="none", label="2D engine (exact)")
    ax.axhline(-tolerance * UM, color="C3", ls=":", lw=1.2,
               label=f"tolerance: {-tolerance * UM:+.3f} {MU}")
    ax.axhline(0.0, color="0.5", lw=0.6)
    for z, r in zip(zs, rows):
        c = r["clearance"] * UM
        ax.annotate(f"{r['section']}\n{c:+.3f} {MU}", (z, c), textcoords="offset points",
                    xytext=(0, 10 if c >= -tolerance * UM else -26), ha="center", fontsize=8,
                    color="C3" if r["clearance"] < -tolerance else "0.15")
    ax.set_xlabel("z from the front (open end of the cup) [mm]" if known else
                  "position along the face width (front \u2192 rear)")
    ax.set_ylabel(f"smallest clearance [{MU}]")
    ax.set_title(title, fontsize=10)
    lo = min([v for _, v in two + mesh] + [-tolerance * UM])
    hi = max([v for _, v in two + mesh] + [0.0])
    pad = 0.25 * (hi - lo or 1.0)
    ax.set_ylim(lo - pad, hi + pad)
    if len(zs) > 1:
        ax.set_xlim(min(zs) - 0.08 * (max(zs) - min(zs) or 1), max(zs) + 0.08 * (max(zs) - min(zs) or 1))
    ax.legend(fontsize=7.5, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_sections(rows: list[dict], tolerance: float, band, path, title: str) -> Path:
    fig = figure_sections(rows, tolerance, band, title)
    with outputs.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    _plt().close(fig)
    return Path(path)


def _clearance_at(pc, s: int, phi: float) -> tuple[float, float]:
    """The mesh check's clearance (right, left) of section ``s`` at the checked position
    nearest to ``phi``."""
    i, j = np.unravel_index(int(np.argmin(np.abs(pc.phi - phi))), pc.phi.shape)
    return float(pc.right[s, i, j]), float(pc.left[s, i, j])


def animation_section(pc) -> int:
    """The section the animation shows: the one with the smallest clearance."""
    return int(np.argmin(pc.min_clearance))


def write_animation(frames: dict, pc, path, title: str, fps: int = 8) -> Path:
    """An animated GIF of the teeth in mesh over one lobe period, in the section with the
    smallest clearance: the CS section of the built circular spline (spaces -1 .. 1) and FS
    teeth -1 .. 1 of the built flexspline, deformed by the section's field (coning included),
    with the mesh check's clearance of tooth 0 at each position. Left: the three teeth;
    right: tooth 0's flanks magnified where they meet the CS."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    s = animation_section(pc)
    phi = np.asarray(frames["phi"])
    fs = frames["fs"][s]                     # per tooth (frames, n, 2)
    cs = np.asarray(frames["cs"][s])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    allx = np.concatenate([t[..., 0].ravel() for t in fs])
    ally = np.concatenate([t[..., 1].ravel() for t in fs])
    ax.set_xlim(float(allx.min()) - 0.1, float(allx.max()) + 0.1)
    ax.set_ylim(float(np.percentile(ally, 0.5)) - 0.1, float(cs[:, 1].max()) + 0.1)
    for a in (ax, bx):
        a.plot(cs[:, 0], cs[:, 1], "-", color="0.25", lw=1.2)
        a.set_aspect("equal")
        a.set_xticks([])
        a.set_yticks([])
    ax.set_title(f"{frames['sections'][s]} section, w0 x {frames['factors'][s]:.4f}",
                 fontsize=9)
    lines = [ax.plot([], [], "-", color="C0" if k == 1 else "C0", lw=1.3,
                     alpha=1.0 if k == 1 else 0.55)[0] for k in range(len(fs))]
    zoom, = bx.plot([], [], "-", color="C0", lw=1.5)
    # the magnified view: around the tooth's flank at mid height, where it meets the CS
    t0 = fs[len(fs) // 2]
    h = float(np.ptp(t0[..., 1]))
    label = fig.text(0.5, 0.02, "", ha="center", fontsize=9)
    fig.suptitle(title, fontsize=10)

    def draw(f):
        for ln, t in zip(lines, fs):
            ln.set_data(t[f, :, 0], t[f, :, 1])
        pts = t0[f]
        zoom.set_data(pts[:, 0], pts[:, 1])
        r, l_ = _clearance_at(pc, s, float(phi[f]))
        worst = min(r, l_)
        zoom.set_color("C3" if worst < 0 else "C0")
        lines[len(fs) // 2].set_color("C3" if worst < 0 else "C0")
        # centre the magnified view on the flank point nearest the CS
        d = np.hypot(pts[:, None, 0] - cs[None, :, 0], pts[:, None, 1] - cs[None, :, 1])
        k = int(np.unravel_index(int(np.argmin(d)), d.shape)[0])
        cx, cy = pts[k]
        w = min(0.03, 0.06 * h + 0.01)
        bx.set_xlim(cx - w, cx + w)
        bx.set_ylim(cy - w, cy + w)
        bx.set_title(f"tooth 0 near the CS (\u00b1{w * 1e3:.0f} {MU})", fontsize=9)
        label.set_text(f"tooth 0 at {math.degrees(phi[f]):+.1f}\u00b0 from the major axis: "
                       f"clearance right {r * UM:+.2f} {MU}, left {l_ * UM:+.2f} {MU}"
                       + ("  (red: penetration)" if worst < 0 else ""))
        return [*lines, zoom, label]

    anim = FuncAnimation(fig, draw, frames=len(phi), blit=False)
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    # written where the report is drawn (a temporary folder moved into place as a whole);
    # pillow takes the format from the name
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=72)
    plt.close(fig)
    return Path(path)
