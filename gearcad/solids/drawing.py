"""2D drawings of the toothed parts: an A3 sheet per part (PDF and SVG, matplotlib) with the
front view, the section through the face width, one tooth (FS) or tooth space (CS) enlarged
with its arcs, and the tooth-data table (:mod:`gearcad.core.tooth_data`); and a DXF of the
front view and the enlarged tooth with dimension entities (ezdxf). Units mm; the tolerances
stated are those of the tooth data and ``GENERAL_TOLERANCE`` elsewhere.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcad.core.geometry2d import Arc, chain_points
from gearcad.files.outputs import atomic_path

A3 = (420 / 25.4, 297 / 25.4)       # inches, landscape
GENERAL_TOLERANCE = "ISO 2768-f"
DETAIL_SCALE = 40


def table_rows(part: str, data: dict) -> list[tuple[str, str]]:
    """The tooth-data table of one part as (label, value) strings; the values are the
    ``tooth_data.json`` numbers rounded to 0.1 um (4 decimals of a mm)."""
    d = data[part]
    f = lambda v: f"{v:.4f}"  # noqa: E731
    rows = [("Module m", f(d["module_mm"])), ("Number of teeth z", str(d["teeth"])),
            ("Circular pitch", f(d["circular_pitch_mm"])),
            ("Pitch diameter", f(d["pitch_diameter_mm"])),
            ("Tip diameter", f(d["tip_diameter_mm"])),
            ("Root diameter", f(d["root_diameter_mm"])),
            ("Tooth thickness (arc, pitch circle)", f(d["tooth_thickness_arc_mm"]))]
    if part == "circular_spline":
        rows.append(("Space width (arc, pitch circle)", f(d["space_width_arc_mm"])))
    for key, label in (("convex_arc", "Convex arc"), ("concave_arc", "Concave arc")):
        if key in d:
            a = d[key]
            rows.append((f"{label} radius", f"{f(a['radius_mm'])} ±{a['tolerance_mm']:g}"))
            rows.append((f"{label} centre x, y", f"{f(a['center_mm'][0])}, "
                                                   f"{f(a['center_mm'][1])}"))
    if part == "circular_spline":
        rows.append(("Measurement between balls", f(d["measurement_between_balls_mm"])))
    else:
        rows.append(("Measurement over balls", f(d["measurement_over_balls_mm"])))
    rows.append(("Ball diameter", f(d["ball_diameter_mm"])))
    if part == "circular_spline":
        rows.append(("Flank deviation from conjugate", f(d["flank_deviation_mm"])))
    return rows


def _part_chains(analysis, dims, part: str):
    from gearcad.solids.outline import (cs_outline, cs_space_closed, fs_outline,
                                        fs_tooth_closed)

    d = analysis.design
    if part == "flexspline":
        outline = [p.prim for p in fs_outline(analysis.profile, d.r_m, d.z1)]
        detail = [p.prim for p in fs_tooth_closed(analysis.profile, d.r_m)]
        inner = dims.flexspline.r_bore
        return outline, detail, {"inner": inner, "pitch": d.r_p1,
                                 "width": dims.flexspline.face_width}
    outline = [p.prim for p in cs_outline(analysis.cs)]
    detail = [p.prim for p in cs_space_closed(analysis.cs)]
    return outline, detail, {"outer": dims.circular_spline.outer_diameter / 2, "pitch": d.r_p2,
                             "width": dims.circular_spline.face_width}


def _circle(ax, r, c=(0, 0), **kw):
    a = np.linspace(0, 2 * math.pi, 721)
    ax.plot(c[0] + r * np.cos(a), c[1] + r * np.sin(a), **kw)


def drawing_figure(analysis, dims, data: dict, part: str):
    """The A3 sheet of ``part`` ("flexspline" or "circular_spline") as a matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    outline, detail, info = _part_chains(analysis, dims, part)
    matplotlib.rcParams["svg.fonttype"] = "none"     # SVG text stays text (searchable)
    fig = plt.figure(figsize=A3)
    title = {"flexspline": "Flexspline", "circular_spline": "Circular spline"}[part]
    # front view ---------------------------------------------------------------------------
    ax = fig.add_axes([0.03, 0.30, 0.40, 0.62])
    pts = chain_points(outline, 2e-3)
    ax.plot(*np.vstack([pts, pts[:1]]).T, "k-", lw=0.5)
    if info.get("outer"):
        _circle(ax, info["outer"], color="k", lw=0.8)
    if info.get("inner"):
        _circle(ax, info["inner"], color="k", lw=0.8)
    _circle(ax, info["pitch"], color="0.4", lw=0.4, ls="-.")
    ax.set_aspect("equal")
    ax.set_title(f"{title}: front view, scale to fit (mm)", fontsize=11)
    ax.tick_params(labelsize=7)
    # tooth detail -------------------------------------------------------------------------
    ax2 = fig.add_axes([0.44, 0.28, 0.27, 0.66])
    for prim in detail:
        p = prim.points(1e-5)
        ax2.plot(p[:, 0], p[:, 1], "k-", lw=1.2)
    rp = info["pitch"]
    xs = np.linspace(-1.5, 1.5, 200) * analysis.design.module
    ax2.plot(xs, np.sqrt(rp**2 - xs**2), color="0.4", lw=0.6, ls="-.")
    d = data[part]
    allp = np.vstack([prim.points(1e-4) for prim in detail])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.25 * float(max(hi - lo))
    flank = analysis.cs.flank_chain() if part == "circular_spline" else None
    for key in ("convex_arc", "concave_arc"):
        if key in d:
            c, r = np.array(d[key]["center_mm"]), d[key]["radius_mm"]
            # the label at the arc of the right flank nearest the centre's direction
            arcs = [p for p in detail if isinstance(p, Arc) and abs(p.radius - r) < 1e-12
                    and p.mid[0] > 0]
            at = np.asarray(arcs[0].mid) if arcs else c
            ax2.annotate(f"R{r:.4f} ±{d[key]['tolerance_mm']:g}", at, fontsize=9,
                         xytext=(at + (at - c) / np.hypot(*(at - c)) * pad * 0.6),
                         arrowprops={"arrowstyle": "->", "lw": 0.6})
    del flank
    b = d["ball"]
    u = np.array(b["contact_point_mm"]) / np.hypot(*b["contact_point_mm"])
    ang = math.pi / analysis.design.z1 if part == "flexspline" else 0.0
    cen = b["ball_center_radius_mm"] * np.array([math.sin(ang), math.cos(ang)])
    _circle(ax2, b["ball_diameter_mm"] / 2, cen, color="tab:blue", lw=0.8)
    ax2.annotate(f"ball Ø{b['ball_diameter_mm']:.2f}", cen, fontsize=9, color="tab:blue",
                 ha="center")
    del u
    lo = np.minimum(lo, cen - b["ball_diameter_mm"] / 2)
    hi = np.maximum(hi, cen + b["ball_diameter_mm"] / 2)
    ax2.set_xlim(lo[0] - pad, hi[0] + pad)
    ax2.set_ylim(lo[1] - pad, hi[1] + pad)
    ax2.set_aspect("equal")
    ax2.set_title(f"{'Tooth' if part == 'flexspline' else 'Tooth space'} detail, "
                  f"enlarged about {DETAIL_SCALE}:1 (mm, gear frame)", fontsize=11)
    ax2.tick_params(labelsize=7)
    ax2.grid(True, lw=0.2)
    # tooth-data table -----------------------------------------------------------------------
    ax3 = fig.add_axes([0.72, 0.30, 0.26, 0.62])
    ax3.axis("off")
    rows = table_rows(part, data)
    tab = ax3.table(cellText=[[k, v] for k, v in rows], colLabels=["Tooth data", "mm"],
                    loc="upper center", colWidths=[0.62, 0.38])
    tab.auto_set_font_size(False)
    tab.set_fontsize(8.5)
    tab.scale(1, 1.45)
    # title block ----------------------------------------------------------------------------
    ax4 = fig.add_axes([0.03, 0.03, 0.95, 0.22])
    ax4.axis("off")
    lines = [f"{title} of {analysis.design.name}   |   units: mm   |   face width "
             f"{info['width']:.3f} mm",
             f"General tolerances {GENERAL_TOLERANCE}; arc radii and centres ± as in the "
             f"table; measurement over/between balls as in the table, to be agreed with the "
             f"tolerance of the tooth thickness",
             "Flank: double circular arc (FS: design arcs; CS: arcs fitted to the exact "
             "conjugate, joined by their common tangent). Cutting data: cs_space_cut.dxf, "
             "cs_flank_points.csv",
             "Gear frame: tooth (FS) / tooth space (CS) 0 centred on +y; coordinates from the "
             "gear axis"]
    for i, t in enumerate(lines):
        ax4.text(0.0, 0.85 - 0.22 * i, t, fontsize=10, transform=ax4.transAxes)
    return fig


def write_drawing(analysis, dims, data: dict, part: str, out_dir,
                  formats=("pdf", "svg")) -> dict:
    """``<part>_drawing.pdf`` and ``.svg`` (``formats``) in ``out_dir``; {file name: Path}."""
    import matplotlib.pyplot as plt

    out = {}
    fig = drawing_figure(analysis, dims, data, part)
    try:
        for ext in formats:
            path = Path(out_dir) / f"{part}_drawing.{ext}"
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format=ext)
            out[f"{part}_drawing.{ext}"] = path
    finally:
        plt.close(fig)
    return out


def write_drawing_dxf(analysis, dims, data: dict, part: str, path) -> Path:
    """The front view (layer OUTLINE) and the tooth detail (layer DETAIL, true size in the gear
    frame, with radius dimensions of the arcs and the ball) with DIMENSION entities."""
    import ezdxf

    from gearcad.solids.export import _add_chain
    from gearcad.solids.outline import Piece

    outline, detail, info = _part_chains(analysis, dims, part)
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    for name, color in (("OUTLINE", 7), ("DETAIL", 1), ("DIMENSIONS", 3)):
        doc.layers.add(name, color=color)
    _add_chain(msp, [Piece(p, False) for p in outline], "OUTLINE")
    _add_chain(msp, [Piece(p, False) for p in detail], "DETAIL")
    d = data[part]
    attrs = {"layer": "DIMENSIONS"}
    r_tip, r_root = d["tip_diameter_mm"] / 2, d["root_diameter_mm"] / 2
    msp.add_diameter_dim(center=(0, 0), radius=r_tip, angle=135, dimstyle="EZ_RADIUS",
                         override={"dimtxt": 0.8}, dxfattribs=attrs).render()
    msp.add_diameter_dim(center=(0, 0), radius=r_root, angle=45, dimstyle="EZ_RADIUS",
                         override={"dimtxt": 0.8}, dxfattribs=attrs).render()
    for key in ("convex_arc", "concave_arc"):
        if key in d:
            c, r = d[key]["center_mm"], d[key]["radius_mm"]
            msp.add_radius_dim(center=c, radius=r, angle=0 if c[0] < 0 else 180,
                               dimstyle="EZ_RADIUS",
                               override={"dimtxt": 0.02, "dimasz": 0.01,
                                         "dimtp": d[key]["tolerance_mm"],
                                         "dimtm": d[key]["tolerance_mm"], "dimtol": 1},
                               dxfattribs=attrs).render()
    from gearcad.solids.export import save_dxf

    return save_dxf(doc, path)
