"""Matplotlib figures drawn with the Agg renderer and saved as PNG, written atomically.

The figures are made at the resolution they are saved at (:func:`new_figure`), so that the
layout (``tight_layout``) measures each text once with the renderer that then draws it
(matplotlib caches text metrics per renderer and resolution). :func:`save_figure` renders the
figure once and writes the pixels with Pillow: ``Figure.savefig`` would lay the figure out a
second time before drawing it, and write an RGBA PNG where the opaque picture needs RGB.
"""

from __future__ import annotations

from pathlib import Path

from gearcad.files.outputs import atomic_path

#: zlib level of the PNGs: within 4 % of the size at level 6, in about half the time
PNG_COMPRESS_LEVEL = 3


def new_figure(figsize, dpi: int = 100, **kw):
    """A matplotlib ``Figure`` on an Agg canvas at ``dpi`` (the resolution it is saved at),
    outside pyplot's figure registry (nothing to close)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, **kw)
    FigureCanvasAgg(fig)
    return fig


def render_rgb(fig, dpi: int | None = None):
    """The figure rendered once by Agg at ``dpi`` (default: its own), as an RGB
    ``PIL.Image``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    if dpi is not None and dpi != fig.dpi:
        fig.set_dpi(dpi)
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(),
                            "raw", "RGBA", 0, 1)
    return rgba.convert("RGB")


def write_png(image, path: str | Path, dpi: float | None = None) -> Path:
    """Write a PIL image as PNG (atomically), with its resolution in the file."""
    kw = {"compress_level": PNG_COMPRESS_LEVEL}
    if dpi:
        kw["dpi"] = (dpi, dpi)
    with atomic_path(path) as tmp:
        image.save(tmp, format="png", **kw)
    return Path(path)


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a matplotlib figure as PNG at ``dpi`` (atomically) and close it."""
    out = write_png(render_rgb(fig, dpi), path, dpi)
    close(fig)
    return out


def close(fig) -> None:
    """Drop a figure from pyplot's registry if it is there."""
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close(fig)
