"""Pictures of the mesh check of the built parts: the smallest clearance along the face width
(PNG) and the teeth in mesh over one lobe of the WG turn (animated GIF), both drawn from what
the check computed (matplotlib, Agg backend; pillow writes the GIF). Lengths in the data are mm
and angles rad; the pictures show µm and degrees."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from gearcad.files import outputs
from gearcad.pictures.figures import new_figure, save_figure

UM = 1e3
MU = "\u00b5m"


#: resolution of the section plot (PNG) and of the animation's frames (GIF)
SECTIONS_DPI = 110
ANIMATION_DPI = 72


def figure_sections(rows: list[dict], tolerance: float, band, title: str):
    """Smallest clearance per section against the position along the face width (z from the
    front, the open end of the cup): the 2D engine, the mesh check (with its band) and the
    tolerance line. Sections without a z (no mesh check) sit evenly from front to rear."""
    fig = new_figure((7.5, 3.6), SECTIONS_DPI)
    ax = fig.subplots()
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
    return save_figure(figure_sections(rows, tolerance, band, title), path, dpi=SECTIONS_DPI)


def _clearance_at(pc, s: int, phi: float) -> tuple[float, float]:
    """The mesh check's clearance (right, left) of section ``s`` at the checked position
    nearest to ``phi``."""
    i, j = np.unravel_index(int(np.argmin(np.abs(pc.phi - phi))), pc.phi.shape)
    return float(pc.right[s, i, j]), float(pc.left[s, i, j])


def animation_section(pc) -> int:
    """The section the animation shows: the one with the smallest clearance."""
    return int(np.argmin(pc.min_clearance))




#: the words of the animation's caption, around its three numbers (angle, clearances)
CAPTION = ("tooth 0 at ", "\u00b0 from the major axis: clearance right ", f" {MU}, left ",
           f" {MU}")
WARNING = "  (red: penetration)"
CAPTION_SIZE = 9                       # pt


class MeshScene:
    """The animation's figure, laid out once: the CS section (left) and the magnified view
    (right), with the artists that move from frame to frame kept apart (``animated``): the FS
    teeth, the CS seen through the magnified view, the numbers of the caption. :meth:`frame`
    sets them for one position of the WG."""

    def __init__(self, frames: dict, pc, title: str, dpi: int = ANIMATION_DPI):
        from scipy.spatial import cKDTree

        self.s = s = animation_section(pc)
        self.pc = pc
        self.phi = np.asarray(frames["phi"], float)
        self.fs = fs = [np.asarray(t, float) for t in frames["fs"][s]]  # per tooth (frames, n, 2)
        self.cs = cs = np.asarray(frames["cs"][s], float)
        self.fig = fig = new_figure((9, 4.2), dpi)
        self.ax, self.bx = ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.4, 1]})
        allx = np.concatenate([t[..., 0].ravel() for t in fs])
        ally = np.concatenate([t[..., 1].ravel() for t in fs])
        ax.set_xlim(float(allx.min()) - 0.1, float(allx.max()) + 0.1)
        ax.set_ylim(float(np.percentile(ally, 0.5)) - 0.1, float(cs[:, 1].max()) + 0.1)
        ax.plot(cs[:, 0], cs[:, 1], "-", color="0.25", lw=1.2)
        # the CS in the magnified view moves with the view's limits: drawn per frame
        self.cs_zoom, = bx.plot(cs[:, 0], cs[:, 1], "-", color="0.25", lw=1.2, animated=True)
        for a in (ax, bx):
            a.set_aspect("equal")
            a.set_xticks([])
            a.set_yticks([])
        ax.set_title(f"{frames['sections'][s]} section, w0 x {frames['factors'][s]:.4f}",
                     fontsize=9)
        self.mid = len(fs) // 2
        self.teeth = [ax.plot(t[0, :, 0], t[0, :, 1], "-", color="C0", lw=1.3,
                              alpha=1.0 if k == self.mid else 0.55, animated=True)[0]
                      for k, t in enumerate(fs)]
        self.zoom, = bx.plot([], [], "-", color="C0", lw=1.5, animated=True)
        # the magnified view: around tooth 0's flank where it meets the CS, a square of one
        # size in every frame
        self.w = w = min(0.03, 0.06 * float(np.ptp(fs[self.mid][..., 1])) + 0.01)
        bx.set_title(f"tooth 0 near the CS (\u00b1{w * 1e3:.0f} {MU})", fontsize=9)
        fig.suptitle(title, fontsize=10)
        self.cs_tree = cKDTree(cs)
        self._centre(0)
        fig.tight_layout(rect=(0, 0.05, 1, 0.95))
        self.values = []
        for phi in self.phi:
            r, l_ = _clearance_at(pc, s, float(phi))
            self.values.append(((f"{math.degrees(phi):+.1f}", f"{r * UM:+.2f}",
                                 f"{l_ * UM:+.2f}"), min(r, l_)))
        self._caption_pieces()

    def __len__(self) -> int:
        return len(self.phi)

    def moving(self, full: bool) -> list:
        """The artists drawn per frame, in the order a full draw paints them: the whole
        caption in one text (``full``) or its numbers."""
        return [*self.teeth, self.cs_zoom, self.zoom,
                *([self.label] if full else self.numbers)]

    def colours(self) -> list:
        """The pure colours of the picture (RGB 0..1, over the white figure), for the GIF's
        palette: those of the lines and the text, the teeth's red where they penetrate."""
        from matplotlib.colors import to_rgba

        out = [(1.0, 1.0, 1.0), (0.0, 0.0, 0.0)]
        for ln in [*self.ax.lines, *self.bx.lines]:
            for c in (ln.get_color(), "C3"):
                r, g, b, a = to_rgba(c, ln.get_alpha())
                out.append(tuple(a * v + (1 - a) for v in (r, g, b)))
        return out

    def _centre(self, f: int) -> None:
        """The magnified view centred on tooth 0's flank point nearest the CS."""
        pts = self.fs[self.mid][f]
        cx, cy = pts[int(np.argmin(self.cs_tree.query(pts)[0]))]
        self.bx.set_xlim(cx - self.w, cx + self.w)
        self.bx.set_ylim(cy - self.w, cy + self.w)

    def caption(self, f: int) -> str:
        """Frame ``f``'s caption: tooth 0's position and the mesh check's clearance of its
        two flanks there, with a warning where it penetrates."""
        (a, r, l_), worst = self.values[f]
        return "".join([CAPTION[0], a, CAPTION[1], r, CAPTION[2], l_, CAPTION[3]]) + \
            (WARNING if worst < 0 else "")

    def frame(self, f: int) -> None:
        """Set the moving artists for frame ``f``: the teeth, the magnified view (red where
        tooth 0 penetrates) and the caption."""
        for ln, t in zip(self.teeth, self.fs):
            ln.set_data(t[f, :, 0], t[f, :, 1])
        pts = self.fs[self.mid][f]
        self.zoom.set_data(pts[:, 0], pts[:, 1])
        values, worst = self.values[f]
        colour = "C3" if worst < 0 else "C0"
        self.zoom.set_color(colour)
        self.teeth[self.mid].set_color(colour)
        self._centre(f)
        # the caption's pieces, left to right from where the centred line starts (on a
        # whole pixel)
        words = self._words + ([self._warning] if worst < 0 else [])
        widths = [self._number_width[v] for v in values]
        x = float(round(self._x_mid - 0.5 * (sum(w[1] for w in words) + sum(widths))))
        self.label.set_text(self.caption(f))
        self.label.set_x(x)
        self._paste = []
        for k, (sprite, w, at, frac) in enumerate(words):
            self._paste.append((sprite, round(x - frac), at))
            x += w
            if k < len(values):
                self.numbers[k].set_text(values[k])
                self.numbers[k].set_x(x)
                x += widths[k]

    def _caption_pieces(self) -> None:
        """The caption, centred under the views: as one text (:attr:`label`, a full draw)
        and as its pieces (the fast path): a text per number, drawn per frame, and the words
        between them drawn once, each into a picture of its own that :meth:`paste_words`
        pastes where the word goes."""
        from matplotlib.transforms import IdentityTransform

        fig = self.fig
        place = IdentityTransform()                     # positions in pixels
        self._x_mid = 0.5 * fig.bbox.width
        self._y = 0.02 * fig.bbox.height                # the baseline, from the bottom
        self.label = fig.text(0, self._y, "", fontsize=CAPTION_SIZE, transform=place,
                              animated=True)
        self.numbers = [fig.text(0, self._y, "", fontsize=CAPTION_SIZE, transform=place,
                                 animated=True) for _ in range(3)]
        renderer = fig.canvas.get_renderer()
        probe = fig.text(0, 0, "", fontsize=CAPTION_SIZE, transform=place)
        cache: dict = {}

        def width(text: str) -> float:
            if text not in cache:
                probe.set_text(text)
                cache[text] = probe.get_window_extent(renderer).width
            return cache[text]

        # digits are of one width in the font: a number takes the width of its digits as 0
        self._number_width = {v: width(re.sub(r"\d", "0", v))
                              for values, _ in self.values for v in values}
        words = [*CAPTION, WARNING]
        sizes = [width(w) for w in words]
        probe.remove()
        # where each word starts in the line, past a whole pixel (the numbers take whole
        # pixels at the resolutions used: their digits' advances are hinted)
        starts = np.cumsum([0.0] + [sizes[k] + self._number_width[v]
                                    for k, v in enumerate(self.values[0][0])])
        starts = [*starts, starts[-1] + sizes[3]]      # the warning after the last word
        fracs = [float(x - math.floor(x)) for x in starts]
        # the words drawn on a strip of their own, one per row, at the same fractions of a
        # pixel as in the frames; each kept with the offset of its picture's corner from the
        # pixel it is placed at
        line = int(math.ceil(2.2 * CAPTION_SIZE * fig.dpi / 72))
        strip = new_figure((fig.get_figwidth(), len(words) * line / fig.dpi), fig.dpi)
        pad = 3
        above = line - line // 3                        # rows above the baseline
        rows = []
        for k, w in enumerate(words):
            base = (len(words) - 1 - k) * line + line // 3 + (self._y - math.floor(self._y))
            strip.text(pad + fracs[k], base, w, fontsize=CAPTION_SIZE, transform=place)
            rows.append(base)
        pic = _render(strip)[..., :3]
        h = pic.shape[0]
        out = []
        for k, (w, base) in enumerate(zip(sizes, rows)):
            top = h - int(math.floor(base)) - above     # the rows of word k
            sprite = pic[top:top + line, : int(math.ceil(pad + w)) + pad]
            out.append((sprite, w, (-pad, -above), fracs[k]))
        self._words, self._warning = out[:4], out[4]

    def paste_words(self, image: np.ndarray) -> None:
        """Paste the words of the caption set by :meth:`frame` into ``image`` (RGB, rows
        from the top, written in place; dark text on the white figure: the darker pixel
        wins)."""
        height = image.shape[0]
        row0 = height - int(math.floor(self._y))               # the baseline's row
        for sprite, x, (dx, dy) in self._paste:
            c0 = int(x) + dx
            r0 = row0 + dy
            r1, c1 = r0 + sprite.shape[0], c0 + sprite.shape[1]
            a, b = max(r0, 0), max(c0, 0)
            r1, c1 = min(r1, height), min(c1, image.shape[1])
            if r1 <= a or c1 <= b:
                continue
            np.minimum(image[a:r1, b:c1], sprite[a - r0:r1 - r0, b - c0:c1 - c0],
                       out=image[a:r1, b:c1])


def _render(fig) -> np.ndarray:
    """The figure drawn once: RGBA (opaque), rows from the top."""
    fig.canvas.draw()
    return _rgba(fig.canvas)


def _rgba(canvas) -> np.ndarray:
    return np.array(canvas.buffer_rgba())


def animation_frames(scene: MeshScene, full_redraw: bool = False):
    """The frames of ``scene`` as RGBA arrays (height, width, 4; opaque), yielded one by
    one. The
    figure is drawn once without its moving artists; each frame then restores that picture,
    draws only the moving artists over it (the axes' frames, their spines, over those, as a
    full draw paints them) and pastes the caption's words. ``full_redraw``: each frame drawn
    as a whole by matplotlib instead, with the caption as one text (the reference the fast
    path is held against)."""
    fig = scene.fig
    canvas = fig.canvas
    moving = scene.moving(full_redraw)
    if full_redraw:
        for a in moving:
            a.set_animated(False)
        try:
            for f in range(len(scene)):
                scene.frame(f)
                yield _render(fig)
        finally:
            for a in moving:
                a.set_animated(True)
        return
    # the spines are painted over the lines: left out of the still picture, drawn per frame
    spines = [sp for ax in (scene.ax, scene.bx) for sp in ax.spines.values()]
    for sp in spines:
        sp.set_animated(True)
    canvas.draw()
    for sp in spines:
        sp.set_animated(False)
    renderer = canvas.get_renderer()
    background = canvas.copy_from_bbox(fig.bbox)
    in_axes = [a for a in moving if a.axes is not None]
    texts = [a for a in moving if a.axes is None]
    for f in range(len(scene)):
        scene.frame(f)
        canvas.restore_region(background)
        for a in in_axes:
            a.draw(renderer)
        for sp in spines:
            sp.draw(renderer)
        for a in texts:
            a.draw(renderer)
        image = _rgba(canvas)
        scene.paste_words(image[..., :3])
        yield image


def _keys(image: np.ndarray) -> np.ndarray:
    """Each pixel's colour as one integer, R + G << 8 + B << 16 (an RGBA array's bytes read
    as little-endian integers, alpha masked off)."""
    rgba = np.ascontiguousarray(image, dtype=np.uint8)
    return rgba.view("<u4")[..., 0] & 0xFFFFFF


def gif_palette(keys: list, colours=(), size: int = 255) -> np.ndarray:
    """One palette (``size`` x 3, uint8) for all frames: ``colours`` (RGB 0..1, the pure
    colours of what is drawn) and then the colours that cover the most pixels in ``keys``
    (colour keys of :func:`_keys`; every second pixel counted). Index 255 stays free."""
    sample = np.concatenate([k[::2, ::2].ravel() for k in keys])
    u, count = np.unique(sample, return_counts=True)
    forced = [int(round(r * 255)) | int(round(g * 255)) << 8 | int(round(b * 255)) << 16
              for r, g, b in colours]
    chosen = list(dict.fromkeys(forced))
    rest = u[np.argsort(-count, kind="stable")]
    rest = rest[~np.isin(rest, chosen)][: max(size - len(chosen), 0)]
    chosen = np.array(chosen[:size] + rest.tolist(), dtype=np.uint32)
    return np.stack([chosen & 0xFF, chosen >> 8 & 0xFF, chosen >> 16 & 0xFF], axis=1) \
        .astype(np.uint8)


class PaletteIndex:
    """Colour keys to palette indices: the nearest palette colour (RGB distance) of each
    colour, found once per colour and kept in a table over all 2**24 colours."""

    UNSET = 255

    def __init__(self, palette: np.ndarray):
        self.palette = np.asarray(palette, np.uint8)
        self.table = np.full(1 << 24, self.UNSET, np.uint8)
        self._pal = self.palette.astype(np.int32)

    def __call__(self, keys: np.ndarray) -> np.ndarray:
        idx = self.table[keys]
        miss = idx == self.UNSET
        if miss.any():
            new = np.unique(keys[miss])
            rgb = np.stack([new & 0xFF, new >> 8 & 0xFF, new >> 16 & 0xFF], axis=1) \
                .astype(np.int32)
            d = ((rgb[:, None, :] - self._pal[None, :, :]) ** 2).sum(axis=2)
            self.table[new] = np.argmin(d, axis=1).astype(np.uint8)
            idx = self.table[keys]
        return idx


def write_gif(images, path, fps: int = 8, colours=()) -> Path:
    """An animated GIF (looping) of RGBA or RGB frames (arrays, rows from the top) with one
    palette for all (:func:`gif_palette`, ``colours`` in it for sure), atomically."""
    from PIL import Image

    images = [np.asarray(im, np.uint8) for im in images]
    if images and images[0].shape[-1] == 3:
        images = [np.concatenate([im, np.full(im.shape[:2] + (1,), 255, np.uint8)], axis=2)
                  for im in images]
    keys = [_keys(im) for im in images]
    pick = np.unique(np.linspace(0, len(keys) - 1, min(len(keys), 8)).round().astype(int))
    palette = gif_palette([keys[i] for i in pick], colours)
    index = PaletteIndex(palette)
    flat = np.zeros((256, 3), np.uint8)
    flat[: len(palette)] = palette
    frames = []
    for k in keys:
        im = Image.fromarray(index(k), "P")
        im.putpalette(flat.ravel().tobytes())
        frames.append(im)
    with outputs.atomic_path(path) as tmp:
        frames[0].save(tmp, format="gif", save_all=True, append_images=frames[1:],
                       duration=int(1000 / fps), loop=0, optimize=False)
    return Path(path)


def write_animation(frames: dict, pc, path, title: str, fps: int = 8) -> Path:
    """An animated GIF of the teeth in mesh over one lobe period, in the section with the
    smallest clearance: the CS section of the built circular spline (spaces -1 .. 1) and FS
    teeth -1 .. 1 of the built flexspline, deformed by the section's field (coning included),
    with the mesh check's clearance of tooth 0 at each position. Left: the three teeth;
    right: tooth 0's flanks magnified where they meet the CS. One frame per position; the
    still parts of the picture are drawn once (:func:`animation_frames`)."""
    scene = MeshScene(frames, pc, title)
    return write_gif(list(animation_frames(scene)), path, fps, scene.colours())
