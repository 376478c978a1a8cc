"""The sensitivity study as a table and a tornado plot."""

from __future__ import annotations

import math

import numpy as np

from gearcad.engineering.sensitivity import Sensitivity
from gearcad.pictures.figures import save_figure

SHOWN = (("concave_exact_shift", "concave flank shift"), ("convex_exact_shift",
                                                          "convex flank shift"),
         ("concave_radius", "concave R"), ("convex_radius", "convex R"))


def table(s: Sensitivity) -> str:
    lines = ["effect of each tolerance (+tol) in um; flank shift > 0: CS material grows",
             f"  {'parameter':<10} {'tol':>9}" + "".join(f" {lab:>20}" for _, lab in SHOWN)]
    for name, eff in s.effect.items():
        tol = s.tolerances[name]
        tol_txt = f"{math.degrees(tol):.3f} deg" if name == "delta_L" else f"{tol * 1e3:.1f} um"
        lines.append(f"  {name:<10} {tol_txt:>9}" + "".join(
            f" {eff[k] * 1e3:>20.3f}" for k, _ in SHOWN))
    if any("min_clearance" in e for e in s.effect.values()):
        lines.append("  minimum clearance, FS as toleranced vs the nominal CS (um at +tol): "
                     + ", ".join(f"{n} {e['min_clearance'] * 1e3:+.3f}"
                                 for n, e in sorted(s.effect.items(),
                                                    key=lambda kv: -abs(kv[1].get(
                                                        "min_clearance", 0.0)))
                                 if math.isfinite(e.get("min_clearance", math.nan))))
    for name, why in s.failed.items():
        lines.append(f"  {name}: perturbed design did not solve ({why})")
    if s.monte_carlo:
        lines.append(f"Monte Carlo ({s.monte_carlo.get('failed', 0)} draws failed to solve):")
        m = s.monte_carlo.get("min_clearance", {})
        if m.get("n"):
            v = np.asarray(m.get("values", []))
            below = f", {np.mean(v < 0):.0%} of draws below 0" if v.size else ""
            lines.append(f"  minimum clearance     mean {m['mean'] * 1e3:+.3f} um, std "
                         f"{m['std'] * 1e3:.3f} um, from {m['min'] * 1e3:+.3f} to "
                         f"{m['max'] * 1e3:+.3f} um{below}")
        for k, lab in SHOWN:
            m = s.monte_carlo.get(k, {})
            if m.get("n"):
                lines.append(f"  {lab:<20} std {m['std'] * 1e3:.3f} um, range "
                             f"{(m['max'] - m['min']) * 1e3:.3f} um over {m['n']} draws")
    return "\n".join(lines)


#: the tornado panels: output key, what it is, and the sign that moves toward interference
TORNADO = (("min_clearance", "minimum clearance, FS as toleranced vs the nominal CS", -1),
           ("concave_exact_shift", "CS concave flank shift (> 0: CS material grows)", +1),
           ("convex_exact_shift", "CS convex flank shift (> 0: CS material grows)", +1))


def _label(name: str, tol: float) -> str:
    if name == "delta_L":
        return f"{name} \u00b1{math.degrees(tol):.3f}\u00b0"
    return f"{name} \u00b1{tol * 1e3:.1f} \u00b5m"


def tornado(ax, s: Sensitivity, key: str, what: str, worse: int) -> None:
    """One sorted tornado: per tolerance, the change of ``key`` at -tol and +tol (linear, from
    the central difference), the widest bar on top; red: the side toward interference."""
    rows = [(n, s.effect[n][key] * 1e3) for n in s.effect
            if key in s.effect[n] and math.isfinite(s.effect[n][key])]
    rows.sort(key=lambda r: abs(r[1]))
    y = list(range(len(rows)))
    for j, (n, e) in enumerate(rows):
        for v, hatch in ((e, None), (-e, "//")):
            bad = v * worse > 0
            ax.barh(j, v, color="tab:red" if bad else "tab:blue", hatch=hatch,
                    edgecolor="white", lw=0)
    ax.set_yticks(y, [_label(n, s.tolerances[n]) for n, _ in rows], fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_ylabel("FS tooth tolerance (each \u00b1 as marked)", fontsize=8)
    ax.set_xlabel("change at \u00b1tolerance [\u00b5m]")
    ax.set_title(what, fontsize=9)
    ax.grid(alpha=0.3, axis="x")


def figure(s: Sensitivity):
    """Sorted tornado charts (minimum clearance and the CS flank shifts) and, with a Monte
    Carlo run, the histogram of the minimum clearance over the draws."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    panels = [t for t in TORNADO if any(t[0] in e for e in s.effect.values())]
    mc = (s.monte_carlo or {}).get("min_clearance", {})
    hist = bool(mc.get("values"))
    n = len(panels) + hist
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.8), squeeze=False)
    axes = list(axes[0])
    for ax, (key, what, worse) in zip(axes, panels):
        tornado(ax, s, key, what, worse)
    if hist:
        ax = axes[-1]
        v = np.asarray(mc["values"]) * 1e3
        ax.hist(v, bins=max(8, min(40, len(v) // 4)), color="0.55", edgecolor="white")
        nom = s.nominal.get("min_clearance")
        if nom is not None and math.isfinite(nom):
            ax.axvline(nom * 1e3, color="k", lw=1.2, label=f"nominal {nom * 1e3:+.3f} \u00b5m")
        ax.axvline(0, color="tab:red", lw=1.0, ls="--", label="0: contact")
        share = float(np.mean(v < 0))
        ax.set_xlabel("minimum clearance over the lobe [\u00b5m]")
        ax.set_ylabel("draws")
        ax.set_title(f"Monte Carlo: {len(v)} FS drawn within the tolerances\n"
                     f"{share:.0%} below 0 (interference)", fontsize=9)
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
    fig.legend(handles=[Patch(color="tab:red", label="toward interference"),
                        Patch(color="tab:blue", label="toward clearance"),
                        Patch(facecolor="white", edgecolor="k", label="solid: +tol"),
                        Patch(facecolor="white", edgecolor="k", hatch="//",
                              label="hatched: -tol")],
               loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Sensitivity to the FS tooth tolerances (exact conjugate; nominal CS)")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot(s: Sensitivity, path) -> None:
    save_figure(figure(s), path, dpi=120)
