"""The sensitivity study as a table and a tornado plot."""

from __future__ import annotations

import math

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
    for name, why in s.failed.items():
        lines.append(f"  {name}: perturbed design did not solve ({why})")
    if s.monte_carlo:
        lines.append(f"Monte Carlo ({s.monte_carlo.get('failed', 0)} draws failed to solve):")
        for k, lab in SHOWN:
            m = s.monte_carlo.get(k, {})
            if m.get("n"):
                lines.append(f"  {lab:<20} std {m['std'] * 1e3:.3f} um, range "
                             f"{(m['max'] - m['min']) * 1e3:.3f} um over {m['n']} draws")
    return "\n".join(lines)


def plot(s: Sensitivity, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(s.effect)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, (key, lab) in zip(axes, SHOWN[:2]):
        vals = [s.effect[n][key] * 1e3 for n in names]
        ax.barh(names, vals, color=["tab:red" if v < 0 else "tab:blue" for v in vals])
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel(f"{lab} at +tolerance (um)")
        ax.grid(alpha=0.3)
    fig.suptitle("CS flank sensitivity to the FS tooth tolerances (exact conjugate)")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
