"""The check report: PNG plots (matplotlib, Agg backend) and one self-contained HTML page.

Lengths are shown in micrometres and angles in degrees here, at the user-facing edge only; the
data handed in is in mm and rad.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import numpy as np

from gearcad.core import outputs

UM = 1e3  # mm -> um


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    with outputs.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    _plt().close(fig)
    return path


def plot_backlash(bl: dict, path: Path, title: str) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    t = bl["tooth"]
    ax.plot(t, bl["backlash_right"] * UM, "o-", ms=3, label="right flank, circumferential")
    ax.plot(t, bl["backlash_left"] * UM, "s-", ms=3, label="left flank, circumferential")
    ax.plot(t, bl["clearance_right"] * UM, ":", color="C0", label="right flank, normal")
    ax.plot(t, bl["clearance_left"] * UM, ":", color="C1", label="left flank, normal")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("FS tooth (0 on the major axis, WG still)")
    ax.set_ylabel("backlash / clearance [um]")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_map(theta, teeth, clearance, path: Path, title: str, limit_um: float = 5.0,
             threshold: float = 0.0) -> Path:
    """Clearance by tooth and WG angle; black contour: interference deeper than
    ``threshold`` (mm)."""
    plt = _plt()
    from matplotlib.colors import TwoSlopeNorm

    fig, ax = plt.subplots(figsize=(8, 5))
    c = np.clip(clearance * UM, -limit_um, 4 * limit_um)
    norm = TwoSlopeNorm(vmin=-limit_um, vcenter=0.0, vmax=4 * limit_um)
    deg = np.degrees(theta)
    im = ax.pcolormesh(deg, teeth, c, cmap="RdBu", norm=norm, shading="nearest")
    bad = clearance < -threshold
    if bad.any() and not bad.all():
        ax.contour(deg, teeth, bad.astype(float), levels=[0.5], colors="k", linewidths=0.8)
    fig.colorbar(im, ax=ax, label=f"min clearance of both flanks [um] (clipped at "
                                  f"-{limit_um:g} / {4 * limit_um:g})")
    ax.set_xlabel("WG turn relative to the CS [deg]")
    ax.set_ylabel("FS tooth")
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def plot_trajectories(traj: dict, cs_outline: np.ndarray, roots_xy, contact, path: Path,
                      title: str) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 6))
    ax.plot(cs_outline[:, 0], cs_outline[:, 1], "k-", lw=0.8, label="CS outline")
    ax.plot(*traj["A"].T, "-", lw=1.2, label="tip corner A (right)")
    ax.plot(*traj["A_left"].T, "-", lw=1.2, label="tip corner A' (left)")
    ax.plot(*traj["origin"].T, "-", lw=1.0, label="tooth origin O1")
    if roots_xy is not None and len(roots_xy):
        ax.plot(*roots_xy[~contact].T, ".", ms=1.5, color="0.6",
                label="roots of the meshing equation (not contact)")
        ax.plot(*roots_xy[contact].T, ".", ms=2.5, color="C3", label="conjugate (contact)")
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(min(traj["origin"][:, 1].min(), 24.3) - 0.05, cs_outline[:, 1].max() + 0.1)
    ax.set_xlabel("x2 [mm]")
    ax.set_ylabel("y2 [mm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return _save(fig, path)


def plot_contact(theta, count, path: Path, title: str, tol_um: float) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.step(np.degrees(theta), count, where="mid")
    ax.set_xlabel("WG turn relative to the CS [deg]")
    ax.set_ylabel(f"teeth with clearance <= {tol_um:g} um")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# HTML


def _fmt(v, scale=1.0, digits=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "&ndash;"
    if isinstance(v, (int, np.integer)) and scale == 1.0:
        return str(int(v))
    return f"{float(v) * scale:.{digits}g}" if abs(float(v) * scale) >= 1e4 else \
        f"{float(v) * scale:.{digits}f}"


def _table(headers, rows) -> str:
    h = "".join(f"<th>{html.escape(x)}</th>" for x in headers)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


CSS = """body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.6em 0}td,th{border:1px solid #bbb;padding:2px 8px;
text-align:right}th{background:#eee}figure{margin:1em 0}img{max-width:100%}
.bad{color:#b00;font-weight:bold}.ok{color:#070;font-weight:bold}"""


def write_html(path: Path, report: dict, figures: dict[str, Path]) -> Path:
    s = report["summary"]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>gearcad check: "
             f"{html.escape(report['name'])}</title><style>{CSS}</style></head><body>",
             f"<h1>Meshing check: {html.escape(report['name'])}</h1>",
             f"<p>CS from the <b>{html.escape(report['cs_principle'])}</b> principle; the FS "
             f"moves by the exact kinematics. {report['settings']['angles']} WG angles over one "
             f"lobe period, {report['settings']['teeth']} teeth, both flanks. Lengths in "
             f"micrometres, angles in degrees.</p>"]
    cls = "ok" if s["verdict"] == "pass" else "bad"
    parts.append(f"<h2>Verdict: <span class='{cls}'>{html.escape(s['verdict_text'])}</span>"
                 "</h2>")
    parts.append(_table(["quantity", "value"], [
        ["minimum clearance [um]", _fmt(s["min_clearance"], UM)],
        ["maximum penetration [um]", _fmt(s["max_penetration"], UM)],
        ["penetration tolerance [um] (fitted arcs' deviation from the conjugate)",
         _fmt(s["penetration_tolerance"], UM)],
        ["worst tooth / flank", f"{s['worst']['tooth']} / {s['worst']['flank']}"],
        ["worst WG turn [deg]", _fmt(math.degrees(s["worst"]["theta"]), 1.0, 3)],
        ["tooth pairs (tooth, angle, flank) interfering", str(s["interfering_pairs"])],
        ["teeth in contact (min / max over the WG turn)",
         f"{s['teeth_in_contact_min']} / {s['teeth_in_contact_max']}"],
    ]))
    parts.append("<h2>Backlash, WG still (teeth from the major axis)</h2>")
    parts.append("<p>Normal clearance: minimum distance of the flank to the CS. Circumferential "
                 "backlash: rotation of the tooth about the gear centre that closes the gap, "
                 "times r_p1 (docs/theory.md section 6). Negative = interference.</p>")
    parts.append(_table(["tooth", "phi [deg]", "right normal [um]", "right circ. [um]",
                         "left normal [um]", "left circ. [um]"],
                        [[r["tooth"], _fmt(math.degrees(r["phi"]), 1.0, 3),
                          _fmt(r["clearance_right"], UM), _fmt(r["backlash_right"], UM),
                          _fmt(r["clearance_left"], UM), _fmt(r["backlash_left"], UM)]
                         for r in report["backlash"]]))
    if report.get("coning"):
        parts.append("<h2>Coning (linear, per face-width section)</h2>")
        parts.append(_table(["section", "w0 factor", "w0 [um]", "min clearance [um]",
                             "max penetration [um]", "interfering pairs", "worst tooth"],
                            [[c["section"], _fmt(c["factor"], 1.0, 4), _fmt(c["w0"], UM, 2),
                              _fmt(c["min_clearance"], UM), _fmt(c["max_penetration"], UM),
                              c["interfering_pairs"], c["worst_tooth"]]
                             for c in report["coning"]]))
    m3 = report.get("mesh_3d")
    if m3:
        parts.append("<h2>3D mesh check (trimesh + python-fcl)</h2>")
        parts.append(_table(["quantity", "value"], [
            ["chord tolerance [um]", _fmt(m3["tolerance"], UM)],
            ["tooth placements (pairs x 2 flanks)", str(m3["pairs"])],
            ["faces: FS half tooth / CS " + ("ring" if "cs_ring" in m3["faces"]
                                             else "ring piece around three spaces"),
             f"{m3['faces']['fs_half_tooth']} / "
             f"{m3['faces'].get('cs_ring', m3['faces'].get('cs_piece'))}"],
            ["3D collisions / 2D interferences",
             f"{m3['collisions_3d']} / {m3['interferences_2d']}"],
            ["largest |3D - 2D| where clear [um]", _fmt(m3["max_clear_deviation"], UM)],
            ["disagreements (all within the chord band unless listed as unexplained)",
             f"{len(m3['disagreements'])} ({m3['unexplained']} unexplained)"],
            ["time [s]", _fmt(m3["time_s"], 1.0, 2)]]))
        if m3["disagreements"]:
            parts.append(_table(["tooth", "WG turn [deg]", "flank", "2D [um]", "3D [um]", "why"],
                                [[r["tooth"], _fmt(math.degrees(r["theta"]), 1.0, 3), r["flank"],
                                  _fmt(r["clearance_2d"], UM), _fmt(r["clearance_3d"], UM),
                                  html.escape(r["why"])] for r in m3["disagreements"][:40]]))
    parts.append("<h2>Figures</h2>")
    for name, p in figures.items():
        data = base64.b64encode(Path(p).read_bytes()).decode("ascii")
        fname = Path(p).name
        parts.append(f"<figure id='{html.escape(name)}'><img alt='{html.escape(fname)}' "
                     f"src='data:image/png;base64,{data}'><figcaption>{html.escape(fname)}: "
                     f"{html.escape(FIGURE_TITLES.get(name, name))}</figcaption></figure>")
    parts.append("</body></html>")
    return outputs.write_text(path, "\n".join(parts))


FIGURE_TITLES = {
    "backlash": "backlash per tooth, both flanks (WG still)",
    "interference_map": "interference map: clearance by tooth and WG angle",
    "trajectories": "trajectories of the tip corners and the origin over a quarter WG turn, "
                    "with the conjugate region",
    "contact": "teeth in contact against the WG angle",
}
