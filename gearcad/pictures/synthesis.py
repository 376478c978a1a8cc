"""The plot of a tooth synthesis: the objective against the evaluations (and the Pareto front
of the feasible candidates where there are two objectives)."""

from __future__ import annotations

from pathlib import Path


def plot_history(path, evals, scores, feasible, title: str, pareto=None, names=None) -> Path:
    """``evals``, ``scores`` (the objective of the feasible candidates), ``feasible`` (bool);
    ``pareto``: ((a, b) of every feasible candidate, (a, b) of the front) for two objectives
    ``names``. Written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from gearcad.files.outputs import atomic_path

    evals, scores = np.asarray(evals), np.asarray(scores, dtype=float)
    ok = np.asarray(feasible, dtype=bool)
    ncols = 2 if pareto is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6 * ncols, 4), squeeze=False)
    ax = axes[0, 0]
    if ok.any():
        ax.plot(evals[ok], scores[ok], ".", ms=3, color="0.6", label="feasible candidates")
        best = np.minimum.accumulate(np.where(ok, scores, np.inf))
        m = np.isfinite(best)
        ax.step(evals[m], best[m], where="post", color="C0", label="best so far")
        if m.any():                   # the best design, also where one candidate is all there is
            k = int(np.flatnonzero(m)[-1])
            ax.plot(evals[k], best[k], "o", color="C0", ms=6)
            ax.annotate(f"best {best[k]:.4g}", (evals[k], best[k]), textcoords="offset points",
                        xytext=(6, 6), fontsize=8, color="C0")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("objective (minimised)")
    ax.set_title(f"{title}: {int(ok.sum())} of {len(evals)} candidates feasible", fontsize=10)
    if ok.any():
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no feasible candidate", transform=ax.transAxes, ha="center",
                va="center", fontsize=10, color="0.4")
    if pareto is not None:
        pts, front = (np.asarray(p, dtype=float).reshape(-1, 2) for p in pareto)
        ax2 = axes[0, 1]
        ax2.plot(pts[:, 0], pts[:, 1], ".", ms=3, color="0.6", label="feasible")
        ax2.plot(front[:, 0], front[:, 1], "o-", color="C3", ms=4, label="Pareto front")
        ax2.set_xlabel(names[0])
        ax2.set_ylabel(names[1])
        ax2.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)
