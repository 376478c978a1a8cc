"""Plots of the conjugate analysis (matplotlib, Agg backend; written atomically)."""

from __future__ import annotations

import math

import numpy as np

from gearcad.pictures.figures import new_figure, save_figure
from gearcad.core.analysis import ConjugateAnalysis
from gearcad.core.geometry2d import chain_points
from gearcad.core.profile import SEGMENTS

BRANCH_COLOURS = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:purple"}


DPI = 130


def plot_analysis(a: ConjugateAnalysis, path) -> None:
    """The conjugate plot of :func:`figure_analysis`, saved as PNG."""
    save_figure(figure_analysis(a), path, dpi=DPI)


def figure_analysis(a: ConjugateAnalysis):
    """Three panels: the FS tooth at the major axis with the conjugate points by branch and the
    fitted CS arcs (S2); the s-phi1 root diagram; the fitted flank's deviation from the exact
    conjugate points."""
    fig = new_figure((15, 6.6), DPI)
    ax1, ax2, ax3 = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.1, 1.0, 0.9]})
    r, cs = a.roots, a.cs
    # (1) S2 geometry
    pose0 = a.kinematics.pose(np.array([0.0]))
    tooth = chain_points(a.profile.tooth_chain(), 2e-4)
    placed = pose0.place(tooth)[:, 0, :]
    ax1.plot(placed[:, 0], placed[:, 1], "k-", lw=1.2, label="FS tooth at the major axis")
    for br in np.unique(r.branch):
        m = r.branch == br
        col = BRANCH_COLOURS.get(int(br), "grey")
        c = m & a.contact
        ax1.plot(r.xy[c, 0], r.xy[c, 1], ".", ms=3, color=col, label=f"branch {br}: contact")
        n = m & ~a.contact
        ax1.plot(r.xy[n, 0], r.xy[n, 1], "x", ms=3.5, mew=0.8, color=col, alpha=0.7,
                 label=f"branch {br}: root, not contact")
    flank = chain_points(cs.flank_chain(), 1e-4)
    ax1.plot(flank[:, 0], flank[:, 1], "r-", lw=1.4, label="fitted CS flank")
    space = chain_points(cs.space_chain(), 1e-4)
    ax1.plot(space[:, 0], space[:, 1], "r:", lw=0.8, label="CS root and tip arcs")
    for rad, lab in ((cs.root_radius, "CS root circle"), (cs.tip_radius, "CS tip circle")):
        g = np.linspace(-0.04, 0.04, 200)
        ax1.plot(rad * np.sin(g), rad * np.cos(g), "--", lw=0.8, color="0.35")
        ax1.annotate(f"{lab} R {rad:.3f} mm", (-0.39, rad * math.cos(0.015) + 0.006),
                     fontsize=7.5, color="0.25")
    ax1.set_xlim(-0.4, 0.55)
    ax1.set_ylim(min(placed[:, 1].min(), cs.tip_radius) - 0.1, cs.root_radius + 0.08)
    ax1.set_aspect("equal")
    ax1.set_xlabel("x2 [mm]")
    ax1.set_ylabel("y2 [mm]")
    ax1.set_title(f"{a.design.name}: conjugate points in the CS frame S2\n"
                  f"({a.principle} principle)", fontsize=10)
    ax1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax1.grid(alpha=0.3)
    # (2) root diagram
    for br in np.unique(r.branch):
        m = r.branch == br
        col = BRANCH_COLOURS.get(int(br), "grey")
        ax2.plot(r.s[m & ~a.contact], r.phi1[m & ~a.contact], "x", ms=2, mew=0.5,
                 color=col, alpha=0.3, label=f"branch {br}: root, not contact")
        ax2.plot(r.s[m & a.contact], r.phi1[m & a.contact], ".", ms=4.5, color=col,
                 label=f"branch {br}: contact")
    for x, lab in ((a.profile.l1, "B"), (a.profile.l2, "C")):
        ax2.axvline(x, color="k", lw=0.6, ls=":")
        ax2.annotate(lab, (x, 0.02), xycoords=("data", "axes fraction"), fontsize=9,
                     ha="left", va="bottom")
    ax2.set_xlabel("s along the FS flank from the tip A [mm]")
    ax2.set_ylabel("phi1, tooth position at contact [rad]")
    ax2.set_title("roots of the meshing equation along the flank\n(" +
                  " | ".join(SEGMENTS) + ", split at B and C)", fontsize=10)
    ax2.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    ax2.grid(alpha=0.3)
    # (3) deviation of the fitted flank from the exact conjugate points
    pts = cs.exact_points
    dist = np.min([p.distance(pts) for p in cs.flank_chain()], axis=0)
    rad = np.hypot(pts[:, 0], pts[:, 1])
    ax3.plot(dist * 1e3, rad, "-", color="tab:red")
    ax3.set_xlabel("distance exact conjugate \u2192 fitted flank [\u00b5m]")
    ax3.set_ylabel("radius in S2 [mm]")
    ax3.set_title(f"fitted CS arcs vs the exact conjugate points\n(largest "
                  f"{dist.max() * 1e3:.3f} \u00b5m)", fontsize=10)
    ax3.grid(alpha=0.3)
    fig.text(0.01, 0.01, "S2: frame fixed to the CS, origin at the gear centre, y2 along the "
             "axis of CS tooth space 0.  Branch: the first (1) or second (2) root of the "
             "meshing equation from the major axis (conjugate regions 1 and 2).  Root, not "
             "contact: a solution covered by another position of the tooth\nor outside the CS "
             "root and tip circles.", fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig
