"""The check report: PNG plots (matplotlib, Agg backend) and one self-contained HTML page.

Lengths are shown in micrometres (µm) and angles in degrees here, at the user-facing edge only;
the data handed in is in mm and rad. Each ``figure_*`` function returns the matplotlib figure
(so its titles and labels can be read back); each ``plot_*`` saves it as PNG.
"""

from __future__ import annotations

import base64
import html
import math
import re
from pathlib import Path

import numpy as np

from gearcad.files import outputs

UM = 1e3  # mm -> µm
MU = "\u00b5m"


#: resolution of the report's PNGs; the figures are laid out at it (text measured once)
DPI = 110


def _subplots(figsize, *args, **kw):
    """A figure at the report's resolution on an Agg canvas, and its axes."""
    from gearcad.pictures.figures import new_figure

    fig = new_figure(figsize, DPI)
    return fig, fig.subplots(*args, **kw)


def _save(fig, path: Path) -> Path:
    from gearcad.pictures.figures import save_figure

    return save_figure(fig, path, dpi=DPI)


# ---------------------------------------------------------------------------------------------
# backlash


def working_flank(bl: dict) -> str:
    """The flank that closes on the teeth in mesh on the side ``tooth > 0`` of the major axis
    (the other side is its mirror image): the one with the smaller median normal clearance."""
    t = np.asarray(bl["tooth"])
    pos = t > 0
    r = np.nanmedian(np.asarray(bl["clearance_right"], float)[pos])
    left = np.nanmedian(np.asarray(bl["clearance_left"], float)[pos])
    return "right" if r <= left else "left"


def in_mesh(bl: dict, flank: str) -> np.ndarray:
    """Teeth whose ``flank`` faces a CS flank (circumferential backlash defined)."""
    v = np.asarray(bl[f"backlash_{flank}"], dtype=float)
    return np.isfinite(v)


def backlash_ranges(bl: dict) -> dict:
    """Backlash range per flank over the teeth ``0..z1/(2 lobes)`` in mesh (mm), and which
    flank works."""
    work = working_flank(bl)
    idle = "left" if work == "right" else "right"
    t = np.asarray(bl["tooth"])
    out = {"working": work, "idle": idle}
    for role, fl in (("working", work), ("idle", idle)):
        v = np.asarray(bl[f"backlash_{fl}"], dtype=float)
        m = (t >= 0) & np.isfinite(v)
        out[role + "_teeth"] = [int(t[m].min()), int(t[m].max())] if m.any() else None
        out[role + "_range"] = [float(v[m].min()), float(v[m].max())] if m.any() else None
    return out


def figure_backlash(bl: dict, title: str, table_teeth: int | None = None):
    """Two panels over the teeth 0..z1/(2 lobes) from the major axis (the other half is the
    mirror image, flanks swapped): the working flank on a linear scale over the teeth in mesh,
    and the idle flank."""
    t = np.asarray(bl["tooth"])
    half = t >= 0
    rng = backlash_ranges(bl)
    work, idle = rng["working"], rng["idle"]
    fig, (ax1, ax2) = _subplots((11, 4.4), 1, 2,
                                gridspec_kw={"width_ratios": [1.35, 1.0]})
    m = half & in_mesh(bl, work)
    tt = t[m]
    circ = np.asarray(bl[f"backlash_{work}"], float)[m] * UM
    norm = np.asarray(bl[f"clearance_{work}"], float)[m] * UM
    ax1.plot(tt, circ, "o-", ms=4, color="C0", label="circumferential backlash")
    ax1.plot(tt, norm, "s:", ms=3, color="C2", label="normal clearance")
    ax1.axhline(0, color="k", lw=0.7)
    if table_teeth:
        ax1.axvspan(-0.5, table_teeth - 0.5, color="0.92", zorder=0,
                    label=f"teeth 0\u2013{table_teeth - 1} (table)")
    if len(circ):
        lo, hi = float(np.min(circ)), float(np.max(circ))
        ax1.annotate(f"circumferential: {lo:+.3f} \u2026 {hi:+.3f} {MU}", xy=(0.5, 0.96),
                     xycoords="axes fraction", va="top", ha="center", fontsize=9,
                     bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    ax1.set_xlabel("FS tooth from the major axis (WG still)")
    ax1.set_ylabel(f"working flank ({work}) [{MU}]")
    ax1.set_title(f"working flank ({work}), {int(m.sum())} teeth in mesh", fontsize=10)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="center right")
    from matplotlib.ticker import MaxNLocator

    ax1.xaxis.set_major_locator(MaxNLocator(integer=True))
    mi = half & in_mesh(bl, idle)
    circ_i = np.asarray(bl[f"backlash_{idle}"], float)[mi] * UM
    norm_i = np.asarray(bl[f"clearance_{idle}"], float)[half] * UM
    ax2.plot(t[mi], circ_i, "o-", ms=3, color="C1", label="circumferential backlash")
    ax2.plot(t[half], norm_i, "s:", ms=2.5, color="C3", label="normal clearance")
    ax2.axhline(0, color="k", lw=0.7)
    ax2.set_xlabel("FS tooth from the major axis (WG still)")
    ax2.set_ylabel(f"idle flank ({idle}) [{MU}]")
    ax2.set_title(f"idle flank ({idle}): the side that opens", fontsize=10)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="upper left")
    ax2.xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(title + "\nteeth > 0; teeth < 0 mirror them with the flanks swapped",
                 fontsize=11)
    fig.tight_layout()
    return fig


def plot_backlash(bl: dict, path: Path, title: str, table_teeth: int | None = None) -> Path:
    return _save(figure_backlash(bl, title, table_teeth), path)


# ---------------------------------------------------------------------------------------------
# clearance map


def map_limits(clearance: np.ndarray, tolerance: float, clear: float = 1e-3) -> tuple[float, float]:
    """Colour range (µm) of the clearance map: down to the deepest interference or twice the
    tolerance, up to ``clear`` (mm, the contact tolerance) or as far as down, so the
    sub-micrometre structure around zero shows."""
    lo = max(2.0 * tolerance * UM, 1.3 * max(0.0, -float(np.min(clearance))) * UM, 0.05)
    return -lo, max(lo, clear * UM)


def figure_map(theta, teeth, clearance, title: str, tolerance: float = 0.0, worst=None,
               clear: float = 1e-3):
    """Clearance by tooth and WG angle on a diverging scale centred on 0 (red: interference,
    blue: clear; clearances beyond the range in grey), the tolerance as a dashed contour
    and a mark on the colour bar, the worst cell marked."""
    from matplotlib import colormaps
    from matplotlib.colors import TwoSlopeNorm

    c = np.asarray(clearance, float) * UM
    lo, hi = map_limits(clearance, tolerance, clear)
    cmap = colormaps["RdBu"].with_extremes(over="0.85", under="black")
    fig, ax = _subplots((8.5, 5.2))
    deg = np.degrees(theta)
    im = ax.pcolormesh(deg, teeth, c, cmap=cmap, norm=TwoSlopeNorm(0.0, lo, hi),
                       shading="nearest")
    if tolerance > 0 and (c < -tolerance * UM).any():
        ax.contour(deg, teeth, c, levels=[-tolerance * UM], colors="k", linewidths=0.9)
    cb = fig.colorbar(im, ax=ax, extend="both")
    cb.set_label(f"clearance, smaller of both flanks [{MU}]\n(grey: above {hi:.2g} {MU}, "
                 "out of mesh)")
    if tolerance > 0:
        cb.ax.axhline(-tolerance * UM, color="k", ls="--", lw=1.2)
        cb.ax.text(1.6, -tolerance * UM, f" tolerance\n -{tolerance * UM:.3f}", va="center",
                   fontsize=7, transform=cb.ax.get_yaxis_transform())
    if worst is not None:
        i, j = worst
        ax.plot(deg[j], teeth[i], marker="o", ms=11, mfc="none", mec="k", mew=1.6)
        txt = (f"worst: {c[i, j]:+.3f} {MU}\ntooth {int(teeth[i])}, WG {deg[j]:.1f}\u00b0")
        ax.annotate(txt, (deg[j], teeth[i]), xytext=(12, 12), textcoords="offset points",
                    fontsize=8, bbox=dict(boxstyle="round", fc="white", ec="0.6"))
    ax.set_xlabel("WG turn relative to the CS [deg]")
    ax.set_ylabel("FS tooth")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_map(theta, teeth, clearance, path: Path, title: str, tolerance: float = 0.0,
             worst=None, clear: float = 1e-3) -> Path:
    return _save(figure_map(theta, teeth, clearance, title, tolerance, worst, clear), path)


# ---------------------------------------------------------------------------------------------
# trajectories and contact


def trajectory_title(design_name: str, traj: dict, lobes: int) -> str:
    """The trajectory plot's title, from the WG turn actually covered."""
    span = math.degrees(float(np.max(traj["wg_turn"])))
    return (f"Tooth paths in the CS frame: {design_name}\n"
            f"WG turn 0\u2013{span:.0f}\u00b0 from the major axis ({lobes}-lobe WG)")


def figure_trajectories(traj: dict, cs_outline: np.ndarray, roots_xy, contact, title: str):
    fig, ax = _subplots((9.5, 5.2))
    ax.plot(cs_outline[:, 0], cs_outline[:, 1], "k-", lw=0.9, label="CS outline")
    ax.plot(*traj["A"].T, "-", lw=1.2, label="tip corner A (right)")
    ax.plot(*traj["A_left"].T, "-", lw=1.2, label="tip corner A' (left)")
    ax.plot(*traj["origin"].T, "-", lw=1.0, label="tooth origin O1")
    if roots_xy is not None and len(roots_xy):
        ax.plot(*roots_xy[~contact].T, "x", ms=2.5, color="0.45",
                label="meshing-equation roots, not contact")
        ax.plot(*roots_xy[contact].T, ".", ms=3, color="C3", label="conjugate (contact)")
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(min(traj["origin"][:, 1].min(), cs_outline[:, 1].min()) - 0.05,
                cs_outline[:, 1].max() + 0.1)
    ax.set_xlabel("x2 [mm]")
    ax.set_ylabel("y2 [mm]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.tight_layout()
    return fig


def plot_trajectories(traj: dict, cs_outline: np.ndarray, roots_xy, contact, path: Path,
                      title: str) -> Path:
    return _save(figure_trajectories(traj, cs_outline, roots_xy, contact, title), path)


def figure_contact(theta, count, title: str, tol_um: float):
    from matplotlib.ticker import MaxNLocator

    count = np.asarray(count)
    fig, ax = _subplots((8, 3.6))
    ax.step(np.degrees(theta), count, where="mid")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylim(count.min() - 1, count.max() + 1)
    ax.set_xlabel("WG turn relative to the CS [deg]")
    ax.set_ylabel(f"teeth with clearance \u2264 {tol_um:g} {MU}")
    ax.set_title(title + f": {count.min()} to {count.max()} teeth", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_contact(theta, count, path: Path, title: str, tol_um: float) -> Path:
    return _save(figure_contact(theta, count, title, tol_um), path)


def figure_mesh(analysis, kin, clearance0, title: str, teeth: int = 2):
    """The teeth in mesh at the major axis with the WG at angle 0, in the CS frame: FS teeth
    ``-teeth .. teeth`` placed by the exact kinematics against the CS tooth spaces, each
    labelled with its clearance at WG angle 0 (``clearance0`` per tooth, mm)."""
    from gearcad.core.geometry2d import _rot, chain_points

    d, cs = analysis.design, analysis.cs
    tooth = chain_points(analysis.profile.tooth_chain(), 2e-4)
    space = chain_points(cs.space_chain(), 2e-4)
    fig, ax = _subplots((9, 3.9))
    p1, p2 = 2 * math.pi / d.z1, 2 * math.pi / d.z2
    lo_y = np.inf
    idx = np.arange(-teeth, teeth + 1)
    pose = kin.pose_at_phi(idx * p1)
    placed = pose.place(tooth)                       # (N, M, 2) in each tooth's space frame
    for j, i in enumerate(idx):
        beta = i * p2                                # tooth i meets space i at WG angle 0
        pts = np.array([_rot(q, beta) for q in placed[:, j, :]])
        ax.plot(pts[:, 0], pts[:, 1], "-", color="C0", lw=1.4,
                label="FS tooth (exact kinematics)" if j == 0 else None)
        cs_pts = np.array([_rot(q, beta) for q in space])
        ax.plot(cs_pts[:, 0], cs_pts[:, 1], "-", color="0.25", lw=1.2,
                label="CS tooth space" if j == 0 else None)
        c = clearance0[int(i) % d.z1] * UM
        mid = pts.mean(axis=0)
        lo_y = min(lo_y, pts[:, 1].min())
        ax.annotate(f"tooth {int(i)}\n{c:+.3f} {MU}", (mid[0], pts[:, 1].min()),
                    xytext=(0, -6), textcoords="offset points", va="top", ha="center",
                    fontsize=8, color="C3" if c < 0 else "k")
    ax.set_aspect("equal")
    ax.set_xlim(-(teeth + 0.6) * p1 * d.r_p1, (teeth + 0.6) * p1 * d.r_p1)
    ax.set_ylim(lo_y - 0.24, cs.root_radius + 0.06)
    ax.set_xlabel("x [mm] (CS frame, WG major axis along +y)")
    ax.set_ylabel("y [mm]")
    ax.set_title(title + "\nper tooth: the smaller clearance of its two flanks at WG angle 0",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=2,
              frameon=False)
    fig.tight_layout()
    return fig


def plot_mesh(analysis, kin, clearance0, path: Path, title: str) -> Path:
    return _save(figure_mesh(analysis, kin, clearance0, title), path)


# ---------------------------------------------------------------------------------------------
# HTML


def _fmt(v, scale=1.0, digits=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "&ndash;"
    if isinstance(v, (int, np.integer)) and scale == 1.0:
        return str(int(v))
    x = float(v) * scale
    return f"{x:.{digits}g}" if abs(x) >= 1e4 else f"{x:.{digits}f}"


def _table(headers, rows, cls: str = "") -> str:
    h = "".join(f"<th>{x}</th>" for x in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    c = f" class='{cls}'" if cls else ""
    return (f"<div class='scroll'><table{c}><thead><tr>{h}</tr></thead><tbody>{body}</tbody>"
            "</table></div>")


def _details(summary: str, inner: str) -> str:
    return f"<details><summary>{html.escape(summary)}</summary>{inner}</details>"


CSS = """*{box-sizing:border-box}
body{font-family:system-ui,sans-serif;max-width:1040px;margin:1.5em auto;padding:0 1em;
color:#222;line-height:1.4}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;
text-align:right;vertical-align:top}th{background:#eee}td:first-child,th:first-child{text-align:left}
.scroll{max-width:100%;overflow-x:auto}
figure{margin:1.2em 0}img{max-width:100%;height:auto;display:block}
figcaption{font-size:0.9em;color:#444}
.verdict{font-size:1.25em;padding:0.6em 0.9em;border-radius:6px;margin:0.8em 0}
.verdict.ok{background:#e6f4e6;border:1px solid #7a7}.verdict.bad{background:#fbe9e9;
border:1px solid #c77}.verdict.warn{background:#fff6e0;border:1px solid #cb7}
.grid{display:flex;flex-wrap:wrap;gap:1.5em}.grid>div{flex:1 1 300px;min-width:0}
.why{text-align:left;max-width:32em}
table.key td:first-child{white-space:nowrap}table.key td:last-child,table.key th:last-child{text-align:left}
table.inputs td:nth-child(3),table.inputs th:nth-child(3){border-left:2px solid #999;text-align:left}
details{margin:0.6em 0;border:1px solid #ddd;border-radius:4px;padding:0.3em 0.7em}
summary{cursor:pointer;font-weight:600}
.verdict ul.reasons{font-size:0.75em;margin:0.4em 0 0 0;padding-left:1.3em}"""


def micro(text: str) -> str:
    """Micrometres written µm (texts made elsewhere may say um)."""
    return re.sub(r"(?<=[\d)]) ?um\b", " \u00b5m", str(text))


def verdict_box(s: dict) -> tuple[str, str, str, list[str]]:
    """(class, headline sentence, rule, reasons) of the verdict box from the summary. The
    reasons are the summary's ``cautions`` (a coning section that interferes outside the
    verdict, a 3D check that disagrees, every warning), or, for a summary without them, made
    here from the coning and 3D verdicts. Amber exactly where the set meshes and there is a
    reason, and the box lists it: never green beside numbers that say otherwise, never amber
    without saying why."""
    cls, text, rule = _verdict(s)
    why = s.get("cautions")
    if why is None:
        why = []
        if s.get("coning_verdict") == "interferes":
            why.append(str(s.get("coning_verdict_text") or "a coning section interferes"))
        if "disagree" in str(s.get("mesh_3d", "")):
            why.append("the 3D check " + str(s["mesh_3d"]))
        if str(s.get("parts_check", "")).startswith("differs"):
            why.append("the mesh check of the built parts " + str(s["parts_check"]))
    why = [micro(w if isinstance(w, str) else w.get("text", w)) for w in why]
    if cls == "ok" and why:
        cls = "warn"
    return cls, text, rule, why


def _verdict(s: dict) -> tuple[str, str, str]:
    """(class, headline sentence, rule) from the summary, tolerant of reports without a
    ``rule`` (then the sentence is made here from the numbers). Amber where the set meshes
    but a coning section interferes or the 3D check disagrees."""
    v = str(s.get("verdict", ""))
    ok = v == "meshes"
    cls = "ok" if ok else "bad"
    if ok and ((s.get("coning_verdict") == "interferes" and not s.get("face_width"))
               or "disagree" in str(s.get("mesh_3d", ""))
               or str(s.get("parts_check", "")).startswith("differs")):
        cls = "warn"
    rule = str(s.get("rule", "") or "")
    text = str(s.get("verdict_text") or v)
    if not rule and "min_clearance" in s:
        pen, tol = s["max_penetration"] * UM, s["penetration_tolerance"] * UM
        w = s.get("worst") or {}
        where = (f"tooth {w.get('tooth')}, {w.get('flank')} flank, WG turn "
                 f"{math.degrees(w.get('theta', 0.0)):.1f}\u00b0") if w else ""
        if pen <= 0:
            text = f"Meshes: every tooth clears the CS; the smallest clearance is " \
                   f"{s['min_clearance'] * UM:.3f} {MU} ({where})."
        elif ok:
            text = (f"Meshes: the deepest penetration, {pen:.3f} {MU} at {where}, is within "
                    f"the tolerance of {tol:.3f} {MU}.")
        else:
            text = (f"Interferes: {pen:.3f} {MU} deep at {where}, beyond the tolerance "
                    f"of {tol:.3f} {MU}.")
        rule = (f"the design meshes when no FS tooth penetrates the CS by more than the "
                f"tolerance ({tol:.3f} {MU}), over every tooth and WG angle of the 2D check")
    return cls, micro(text), micro(rule)


def verdict_lines(s: dict) -> list[str]:
    """The parts of the verdict, each one line: the design at w0, the coning sections (2D),
    the mesh check of the built parts."""
    out = []
    head = str(s.get("verdict_text", "")).lower()
    if s.get("design_verdict_text") and str(s["design_verdict_text"]).lower() not in head:
        out.append(f"Nominal section (2D engine, exact): {s['design_verdict_text']}")
    if s.get("coning_verdict_text") and s.get("coning_verdict") != "not run":
        out.append(f"Coning sections (2D engine): {s['coning_verdict_text']}")
    if s.get("parts_check"):
        out.append(f"Mesh check of the built parts: {s['parts_check']}")
    elif s.get("mesh_3d"):
        out.append(f"3D confirmation: {s['mesh_3d']}")
    return [micro(x) for x in out]


def _where(s: dict) -> str:
    w = s.get("worst") or {}
    if not w:
        return "&ndash;"
    return (f"tooth {w.get('tooth')}, {w.get('flank')} flank, WG turn "
            f"{math.degrees(w.get('theta', 0.0)):.2f}&deg;")


def design_rows(design) -> list:
    t = design.tooth
    rows = [["module m [mm]", _fmt(design.module)], ["FS teeth z1", str(design.z1)],
            ["CS teeth z2", str(design.z2)], ["ratio z1/(z2 - z1)", _fmt(design.ratio, 1, 1)],
            ["WG lobes", str(design.lobes)], ["deformation model", html.escape(design.model)],
            [f"radial deformation w0 [{MU}]", _fmt(design.w0, UM, 1)],
            ["neutral radius r_m [mm]", _fmt(design.r_m)]]
    names = {"ha": "addendum ha [mm]", "h": "tooth height h [mm]",
             "ds": "distance from the neutral line to the root line ds [mm]", "rho_a": "convex arc radius rho_a [mm]",
             "rho_f": "concave arc radius rho_f [mm]", "la": "convex centre la [mm]",
             "Xa": "convex centre Xa [mm]", "lf": "concave centre lf [mm]",
             "Xf": "concave centre Xf [mm]", "hl": "common tangent hl [mm]"}
    for k, lab in names.items():
        rows.append([lab, _fmt(getattr(t, k))])
    rows.append(["tangent angle delta_L [deg]", _fmt(math.degrees(t.delta_L), 1, 3)])
    return rows


def key_rows(report: dict, contact: list | None) -> list:
    s = report["summary"]
    rows = [[f"minimum clearance [{MU}]",
             f"{_fmt(s['min_clearance'], UM, 3)} at {_where(s)}"],
            [f"tolerance (allowed penetration) [{MU}]",
             _fmt(s["penetration_tolerance"], UM, 3)]]
    bl = report.get("backlash_lobe")
    if bl and bl.get("tooth"):
        arr = {k: np.array([np.nan if x is None else x for x in v], float)
               for k, v in bl.items()}
        rng = backlash_ranges(arr)
        for role in ("working", "idle"):
            r, tt = rng[role + "_range"], rng[role + "_teeth"]
            val = "&ndash;" if r is None else (f"{_fmt(r[0], UM, 3)} &hellip; {_fmt(r[1], UM, 3)}"
                                               f" (teeth {tt[0]}&ndash;{tt[1]})")
            rows.append([f"backlash, {role} flank ({rng[role]}) [{MU}]", val])
    tol = report["settings"].get("contact_tol")
    rows.append([(f"teeth within {tol * UM:g} {MU} of contact, unloaded, over the WG turn "
                  f"(min / max)" if tol else "teeth in contact over the WG turn (min / max)"),
                 f"{s['teeth_in_contact_min']} / {s['teeth_in_contact_max']} of "
                 f"{report['settings']['teeth']}"])
    if contact:
        p0 = max(c["p0_max_MPa"] for c in contact)
        lam = min(c["film_ratio_min"] for c in contact)
        rows.append(["maximum contact pressure p0 [MPa]", _fmt(p0, 1, 0)])
        rows.append(["smallest film ratio h_min / Ra", _fmt(lam, 1, 2)])
    md = report.get("modification")
    if md and md.get("margin_um") is not None:
        rows.append([f"tooth modification: margin over the face width [{MU}]",
                     f"{md['margin_um']:.3f} ({html.escape(md['axial'])} law, allowance "
                     f"{md['backlash_allowance_um']:g} {MU})"])
    ld = report.get("loaded")
    if ld:
        k = ld["torsional_stiffness_Nm_per_rad"]
        rows.append(["torsional stiffness K1 / K2 / K3 [N m/rad]",
                     f"{k['K1']:.3g} / {k['K2']:.3g} / {k['K3']:.3g} (T1 {k['T1_Nm']:.3g}, "
                     f"T2 {k['T2_Nm']:.3g} N m)"])
        rows.append(["lost motion (&plusmn;4 % rated) / twist at rated [arcmin]",
                     f"{ld['lost_motion_arcmin']:.3f} / {ld['twist_at_rated_arcmin']:.3f}"])
        rated = ld["efficiency"]
        if rated["torques_Nm"]:
            i = int(np.argmin([abs(v - 1000) for v in rated["speeds_rpm"]]))
            rows.append([f"efficiency at {rated['speeds_rpm'][i]:g} rpm, rated torque "
                         f"{ld['rated_torque_Nm']:.3g} N m",
                         f"{rated['table'][i][-1]:.1%}"])
        st = ld["fs_stress_MPa"]
        rows.append(["FS Goodman safety factor (critical stress)",
                     f"{st['safety_factor']:.2f} ({html.escape(st['critical'])}; target "
                     f"{st['target']:g})"])
    return rows


def mesh_3d_section(m3: dict) -> str:
    rows = [[f"chord tolerance [{MU}]", _fmt(m3["tolerance"], UM)],
            ["tooth placements (pairs x 2 flanks)", str(m3["pairs"])],
            ["faces: FS half tooth / CS " + ("ring" if "cs_ring" in m3["faces"]
                                             else "ring piece around three spaces"),
             f"{m3['faces']['fs_half_tooth']} / "
             f"{m3['faces'].get('cs_ring', m3['faces'].get('cs_piece'))}"],
            ["3D collisions / 2D interferences",
             f"{m3['collisions_3d']} / {m3['interferences_2d']}"],
            [f"largest |3D - 2D| where clear [{MU}]", _fmt(m3["max_clear_deviation"], UM)],
            ["placements where 3D and 2D disagree",
             f"{len(m3['disagreements'])} ({m3['unexplained']} not explained by the mesh "
             "chords)"],
            ["time [s]", _fmt(m3["time_s"], 1.0, 2)]]
    out = [_table(["quantity", "value"], rows)]
    dis = m3.get("disagreements") or []
    if dis:
        band = m3.get("band", 2 * m3.get("tolerance", 0.0)) * UM
        out.append("<p>Where the 3D mesh check and the exact 2D distance disagree on whether a "
                   "tooth touches, and why. The meshes' flat triangles lie up to the chord "
                   f"tolerance inside the true curved flanks, so where the exact 2D clearance "
                   f"is within &plusmn;{band:.3f} {MU} of zero (twice the chord tolerance) the "
                   "facets, not the flanks, decide contact: such a disagreement is expected "
                   "and says nothing about the design. Any other is listed as not explained."
                   "</p>")
        out.append(_table(["tooth", "WG turn [deg]", "flank", f"2D [{MU}]", f"3D [{MU}]",
                           "reason"],
                          [[r["tooth"], _fmt(math.degrees(r["theta"]), 1.0, 3), r["flank"],
                            _fmt(r["clearance_2d"], UM), _fmt(r["clearance_3d"], UM),
                            f"<span class='why'>{html.escape(plain_reason(r, m3))}</span>"]
                           for r in dis[:60]]))
        if len(dis) > 60:
            out.append(f"<p>{len(dis) - 60} more in report.json.</p>")
    return "".join(out)


def plain_reason(r: dict, m3: dict) -> str:
    """One plain sentence for a 2D/3D disagreement."""
    band = m3.get("band", 2 * m3.get("tolerance", 0.0)) * UM
    c2, c3 = r.get("clearance_2d"), r.get("clearance_3d")
    why = str(r.get("why", ""))
    if c2 is None or c3 is None:
        return micro(why)
    c2, c3 = c2 * UM, c3 * UM
    if "unexplained" in why.lower() or abs(c2) > band + 1e-12:
        return (f"Not explained by the mesh: the exact 2D clearance is {c2:+.3f} {MU}, the 3D "
                f"check finds {c3:+.3f} {MU} ({micro(why)}).")
    return (f"2D within \u00b1{band:.3f} {MU} of zero: the mesh facets decide")


#: the page's sections (h2) in the order it shows them, after the verdict box, the verdict's
#: parts and its rule (docs/guide.md describes the page in this order)
PAGE_SECTIONS = ("Key figures", "Design inputs", "Figures", "Details")


def write_html(path: Path, report: dict, figures: dict[str, Path], design=None,
               contact: list | None = None, captions: dict | None = None) -> Path:
    """The report page: the verdict box (with every reason it is amber), the verdict's parts
    and rule, then :data:`PAGE_SECTIONS`."""
    parts = (_head_sections(report, design, contact) + _figure_sections(figures, captions)
             + _file_links(report) + _detail_sections(report) + ["</body></html>"])
    return outputs.write_text(path, "\n".join(parts))


def _head_sections(report: dict, design=None, contact: list | None = None) -> list[str]:
    s = report["summary"]
    if "cautions" not in s and report.get("warnings"):   # a summary made without them
        s = {**s, "cautions": verdict_box(s)[3] + list(report["warnings"])}
    cls, verdict, rule, why = verdict_box(s)
    name = html.escape(report["name"])
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>gearcad check: {name}</title><style>{CSS}</style></head><body>",
             f"<h1>Meshing check: {name}</h1>",
             f"<div class='verdict {cls}' id='verdict'>{html.escape(verdict)}"
             + ("<ul class='reasons'>" + "".join(f"<li>{html.escape(w)}</li>" for w in why)
                + "</ul>" if why else "") + "</div>"]
    lines = verdict_lines(s)
    if lines:
        parts.append("<ul class='verdicts'>" + "".join(f"<li>{html.escape(x)}</li>"
                                                       for x in lines) + "</ul>")
    if rule:
        parts.append(f"<p><b>Rule:</b> {html.escape(rule)}</p>")
    parts.append(f"<p>CS from the <b>{html.escape(report['cs_principle'])}</b> principle; the FS "
                 f"moves by the exact kinematics. {report['settings']['angles']} WG angles over "
                 f"one lobe period, {report['settings']['teeth']} teeth, both flanks. Lengths in "
                 f"{MU} unless marked, angles in degrees.</p>")
    parts.append("<h2>Key figures</h2>" + _table(["quantity", "value"],
                                                  key_rows(report, contact), "key"))
    if design is not None:
        rows = design_rows(design)
        half = (len(rows) + 1) // 2
        pairs = [a + b for a, b in zip(rows[:half], rows[half:] + [["", ""]])]
        parts.append("<h2>Design inputs</h2>" + _table(["input", "value", "input", "value"],
                                                       pairs, "inputs"))
    return parts


def _figure_sections(figures: dict[str, Path], captions: dict | None) -> list[str]:
    parts = []
    parts.append("<h2>Figures</h2>")
    captions = captions or {}
    for key, p in figures.items():
        data = base64.b64encode(Path(p).read_bytes()).decode("ascii")
        fname = Path(p).name
        mime = "image/gif" if fname.lower().endswith(".gif") else "image/png"
        parts.append(f"<figure id='{html.escape(key)}'><img alt='{html.escape(fname)}' "
                     f"src='data:{mime};base64,{data}'><figcaption>{html.escape(fname)}: "
                     f"{html.escape(captions.get(key, FIGURE_TITLES.get(key, key)))}"
                     f"</figcaption></figure>")
    return parts


def _file_links(report: dict) -> list[str]:
    """Links to the files beside the page: the assembly as it runs (``assembly.glb``)."""
    a = report.get("assembly")
    if not a:
        return []
    r = a["residual"]
    name = html.escape(a["file"])
    return [f"<p id='assembly'><b>The assembly as it runs:</b> <a href='{name}'>{name}</a> "
            f"({a['bytes'] / 1e6:.2f} MB, binary glTF: open it in a glTF viewer or Blender), "
            f"one lobe of the WG turn in {a['keyframes']} keyframes over {a['seconds']:g} s, "
            f"looping. Each FS tooth rides on the deformed neutral curve as a rigid body, "
            f"within {r['teeth'] * 1e3:.2f} {MU} of the check's field in every section "
            f"(the rim within {r['rim'] * 1e3:.2f} {MU}); a viewing file, the clearances "
            f"are the report's.</p>"]


def _detail_sections(report: dict) -> list[str]:
    s = report["summary"]
    parts = []
    parts.append("<h2>Details</h2>")
    parts.append(_details("Summary numbers", _table(["quantity", "value"], [
        [f"minimum clearance [{MU}]", _fmt(s["min_clearance"], UM)],
        [f"maximum penetration [{MU}]", _fmt(s["max_penetration"], UM)],
        [f"tolerance [{MU}] ({html.escape(micro(s.get('penetration_tolerance_why', '')))})",
         _fmt(s["penetration_tolerance"], UM)],
        ["where", _where(s)],
        ["(tooth, WG angle, flank) cells with any penetration",
         f"{s['interfering_pairs']} (all within the tolerance)"
         if s.get("interfering_pairs_beyond_tolerance", 1) == 0 else str(s["interfering_pairs"])],
        ["cells with penetration beyond the tolerance",
         str(s.get("interfering_pairs_beyond_tolerance", "&ndash;"))]])))
    parts.append(_details("Backlash per tooth, WG still (teeth from the major axis)",
                          "<p>Normal clearance: minimum distance of the flank to the CS. "
                          "Circumferential backlash: rotation of the tooth about the gear "
                          "centre that closes the gap, times r_p1. Negative: interference.</p>"
                          + _table(["tooth", "phi [deg]", f"right normal [{MU}]",
                                    f"right circ. [{MU}]", f"left normal [{MU}]",
                                    f"left circ. [{MU}]"],
                                   [[r["tooth"], _fmt(math.degrees(r["phi"]), 1.0, 3),
                                     _fmt(r["clearance_right"], UM), _fmt(r["backlash_right"], UM),
                                     _fmt(r["clearance_left"], UM), _fmt(r["backlash_left"], UM)]
                                    for r in report["backlash"]])))
    if report.get("coning"):
        head = "Coning: the face width sections (linear cup model)"
        inner = ""
        if s.get("coning_verdict_text"):
            inner += f"<p>{html.escape(micro(s['coning_verdict_text']))}</p>"
        inner += _table(["section", "w0 factor", f"w0 [{MU}]", f"min clearance [{MU}]",
                         f"max penetration [{MU}]", "cells with penetration", "worst tooth"],
                        [[c["section"], _fmt(c["factor"], 1.0, 4), _fmt(c["w0"], UM, 2),
                          _fmt(c["min_clearance"], UM), _fmt(c["max_penetration"], UM),
                          c["interfering_pairs"], c["worst_tooth"]] for c in report["coning"]])
        parts.append(_details(head, inner))
    rows = s.get("face_width")
    if rows:
        inner = ""
        if s.get("parts_check"):
            inner += f"<p>{html.escape(micro(s['parts_check']))}</p>"
        pc = report.get("parts_check") or {}
        if pc:
            src = ", ".join(f"{k.replace('_', ' ')}: {v}" for k, v in pc["sources"].items())
            inner += (f"<p>Parts: {html.escape(src)}. Band {pc['band'] * UM:.3f} {MU} "
                      f"(deflection FS {pc['deflection']['flexspline'] * UM:.3f} {MU}, CS "
                      f"{pc['deflection']['circular_spline'] * UM:.3f} {MU}); "
                      f"{pc['angles']} WG angles; {pc['time_s']:.1f} s.</p>")
        fmt = lambda v: "&ndash;" if v is None else _fmt(v, UM)  # noqa: E731

        def where(w):
            if not w:
                return "&ndash;"
            return (f"tooth {w['tooth']}, {w['flank']}, "
                    f"{math.degrees(w['theta']):.2f}&deg;")

        inner += _table(["section", "z [mm]", "w0 factor", f"2D engine [{MU}]", "where (2D)",
                         f"mesh check [{MU}]", "where (mesh)", "counts", "differ beyond band"],
                        [[r["section"], "&ndash;" if r.get("z") is None else _fmt(r["z"], 1.0, 3),
                          _fmt(r["factor"], 1.0, 4), fmt(r.get("clearance_2d")),
                          where(r.get("where_2d")), fmt(r.get("clearance_mesh")),
                          where(r.get("where_mesh")), html.escape(r["source"]),
                          "yes" if r.get("disagrees") else "no"] for r in rows])
        parts.append(_details("The face width: smallest clearance per section (2D engine and "
                              "mesh check of the built parts)", inner))
    for key, title, render in (
            ("modification", "Tooth modification of the flexspline (the CS is the nominal one)",
             modification_tables),
            ("loaded", "Loaded behaviour at the rated torque (gearcad load)", loaded_tables),
            ("tooth_data", "Tooth data and inspection dimensions (as in tooth_data.json)",
             tooth_data_table)):
        if report.get(key):
            parts.append(_details(title, render(report[key])))
    m3 = report.get("mesh_3d")
    if m3:
        st = s.get("mesh_3d")
        inner = f"<p>{html.escape(micro(st))}</p>" if isinstance(st, str) and st else ""
        parts.append(_details("3D confirmation (trimesh + python-fcl) and the 2D/3D comparison",
                              inner + mesh_3d_section(m3)))
    return parts


def modification_tables(md: dict) -> str:
    """The modification as a drawing states it (allowance, relief, the axial law per half:
    end values and taper angles) and the residual clearance per axial section."""
    law = md["law"]
    ang = law["taper_angle_deg"]
    rows = [["backlash allowance [" + MU + "]", f"{md['backlash_allowance_um']:.3f} "
             f"({html.escape(md['backlash_allowance_on'])})"],
            ["tip relief depth / length [" + MU + "]",
             f"{md['tip_relief_um']:.3f} / {md['tip_relief_length_um']:.3f}"],
            ["axial law", f"{html.escape(md['axial'])} ({html.escape(law['shape'])}), nominal "
             f"section at z = {md['nominal_section_z_mm']:.3f} mm"],
            ["radial shift at the front / rear end face [" + MU + "]",
             f"{law['shift_front_um']:.3f} / {law['shift_rear_um']:.3f}"],
            ["thinning at the front / rear end face [" + MU + "]",
             f"{law['thinning_front_um']:.3f} / {law['thinning_rear_um']:.3f}"],
            ["taper angle of the tip cone, front / rear half [deg]",
             f"{ang['front']:.5f} / {ang['rear']:.5f}"]]
    if md.get("margin_um") is not None:
        rows.append(["margin: the smallest clearance over the sections [" + MU + "]",
                     f"{md['margin_um']:.3f}"])
    out = _table(["quantity", "value"], rows)
    secs = md.get("sections") or []
    if secs:
        out += _table(["z [mm]", "w0 factor", f"shift [{MU}]", f"thinning [{MU}]",
                       f"min clearance [{MU}]", "worst flank"],
                      [[_fmt(r["z_mm"], 1.0, 3), _fmt(r["w0_factor"], 1.0, 4),
                        _fmt(r["shift_um"], 1.0, 3), _fmt(r["thinning_um"], 1.0, 3),
                        _fmt(r["min_clearance_um"], 1.0, 3), html.escape(r["worst_flank"])]
                       for r in secs])
    return out


SERIES_NAMES = {"cs": "circular_spline"}


def loaded_tables(ld: dict) -> str:
    """The loaded section's tables: the series stiffnesses and the twist shares, the
    efficiency by speed and torque, the FS stresses and the safety factor."""
    k = ld["torsional_stiffness_Nm_per_rad"]
    ser = ld["series_stiffness_Nm_per_rad"]
    share = ld["twist_share_at_rated"]
    ls = ld["load_sharing"]
    st = ld["fs_stress_MPa"]
    out = [f"<p>Rated torque {ld['rated_torque_Nm']:.4g} N m: {ls['teeth_loaded_min']} to "
           f"{ls['teeth_loaded_max']} teeth carry load, the largest tooth load is "
           f"{ls['max_tooth_load_N']:.4g} N. Three-slope fit K1 {k['K1']:.3g}, K2 "
           f"{k['K2']:.3g}, K3 {k['K3']:.3g} N m/rad; the dominant compliance is the "
           f"{html.escape(str(ld['dominant_compliance']))}.</p>"]
    out.append(_table(["compliance", "stiffness [N m/rad]", "share of the twist at rated"],
                      [[html.escape(n.replace("_", " ")),
                        _fmt(ser[SERIES_NAMES.get(n, n)], 1, 4)
                        if ser.get(SERIES_NAMES.get(n, n)) is not None
                        else "load-dependent (Hertz)",
                        f"{v:.0%}"] for n, v in share.items()]))
    eff = ld["efficiency"]
    out.append("<p>Efficiency (rows: input speed; columns: output torque).</p>")
    out.append(_table(["rpm"] + [f"{t:.3g} N m" for t in eff["torques_Nm"]],
                      [[f"{v:g}"] + [f"{e:.1%}" for e in row]
                       for v, row in zip(eff["speeds_rpm"], eff["table"])]))
    names = (("rim bending", "rim_bending"), ("rim bending, thin-ring closed form",
                                              "rim_bending_closed_form"),
             ("tooth root", "tooth_root"), ("wall torsional shear", "wall_shear"),
             ("diaphragm bending", "diaphragm_bending"), ("diaphragm shear", "diaphragm_shear"))
    rows = [[a, _fmt(st.get(b), 1, 4)] for a, b in names if st.get(b) is not None]
    rows.append(["Goodman safety factor", f"{st['safety_factor']:.2f} "
                 f"({html.escape(st['critical'])}, {html.escape(st['material']['name'])}; "
                 f"target {st['target']:g})"])
    out.append(_table(["FS stress at rated [MPa]", "value"], rows))
    if ld.get("warnings"):
        out.append("<ul>" + "".join(f"<li>{html.escape(w)}</li>" for w in ld["warnings"])
                   + "</ul>")
    return "".join(out)


#: the rows of the tooth-data table: (label, key in each part's record, mm or plain)
TOOTH_DATA_ROWS = (
    ("module [mm]", "module_mm"), ("teeth", "teeth"),
    ("circular pitch [mm]", "circular_pitch_mm"), ("pitch diameter [mm]", "pitch_diameter_mm"),
    ("tip diameter [mm]", "tip_diameter_mm"), ("root diameter [mm]", "root_diameter_mm"),
    ("tooth thickness at the pitch circle, arc [mm]", "tooth_thickness_arc_mm"),
    ("tooth thickness at the pitch circle, chordal [mm]", "tooth_thickness_chordal_mm"),
    ("space width at the pitch circle, arc [mm]", "space_width_arc_mm"),
    ("ball diameter [mm]", "ball_diameter_mm"),
    ("measurement over balls (FS) / between balls (CS) [mm]", None),
)


def _td_value(rec: dict, key):
    if key is None:
        v = rec.get("measurement_over_balls_mm", rec.get("measurement_between_balls_mm"))
    else:
        v = rec.get(key)
    if v is None:
        return "&ndash;"
    return str(v) if isinstance(v, int) else f"{v:.4f}"


def _arc_text(arc: dict | None) -> str:
    if not arc:
        return "&ndash;"
    c = arc["center_mm"]
    return (f"R {arc['radius_mm']:.4f} &plusmn; {arc['tolerance_mm'] * 1e3:.1f} {MU}, "
            f"centre ({c[0]:.4f}, {c[1]:.4f})")


def tooth_data_table(td: dict) -> str:
    """The FS and CS tooth data side by side: the dimensions a shop inspects, with the arc
    radii and centres of each flank (gear frame, mm) and the measurement over (FS) or
    between (CS) two balls."""
    fs, cs = td["flexspline"], td["circular_spline"]
    rows = [[html.escape(label), _td_value(fs, key), _td_value(cs, key)]
            for label, key in TOOTH_DATA_ROWS]
    rows.append(["convex arc (FS tooth tip side / CS flank near the tip)",
                 _arc_text(fs.get("convex_arc")), _arc_text(cs.get("convex_arc"))])
    rows.append(["concave arc (FS root side / CS flank near the root)",
                 _arc_text(fs.get("concave_arc")), _arc_text(cs.get("concave_arc"))])
    dev = cs.get("flank_deviation_mm")
    note = (f"<p>Centres in the gear frame (tooth or tooth space 0 on +y, right flank). The CS "
            f"flank as built is {dev * 1e3:.3f} {MU} from the exact conjugate"
            f" ({html.escape(str(cs.get('flank_join', '')))}).</p>" if dev is not None else "")
    return note + _table(["quantity", "flexspline", "circular spline"], rows, "tooth-data")


FIGURE_TITLES = {
    "mesh": "the teeth in mesh at the major axis, WG angle 0, each with its clearance",
    "backlash": "backlash per tooth with the WG still: working flank (linear, teeth in mesh) "
                "and idle flank",
    "interference_map": "clearance by tooth and WG angle, diverging scale centred on 0 "
                        "(red: penetration), tolerance dashed, worst cell circled",
    "trajectories": "paths of the tip corners and the tooth origin in the CS frame, with the "
                    "conjugate points",
    "contact": "teeth in contact against the WG angle",
    "sections": "smallest clearance per section along the face width: the 2D engine and the "
                "mesh check of the built parts (with its band), and the tolerance",
    "loaded": "loaded behaviour: twist against torque with its three-slope fit, load per tooth "
              "at the rated torque, efficiency against torque at each speed, FS stresses",
    "animation": "the teeth in mesh over one lobe of the WG turn, drawn from the deformed "
                 "section polylines of the built parts in the section with the smallest "
                 "clearance (tooth 0 red where it penetrates; right: magnified)",
}
