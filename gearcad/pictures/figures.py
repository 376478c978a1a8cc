"""Saving matplotlib figures: PNG, written atomically, Agg backend."""

from __future__ import annotations

from pathlib import Path

from gearcad.files.outputs import atomic_path


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a matplotlib figure as PNG (atomically) and close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return Path(path)
