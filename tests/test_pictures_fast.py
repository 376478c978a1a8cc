"""The pictures drawn the cheap way look as matplotlib draws them: the animation's frames
(the still parts drawn once, the moving ones per frame) against full redraws, the GIF against
its frames, the PNGs written from one render against ``savefig``."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from gearcad.pictures import mesh_animation as ma
from gearcad.pictures.figures import new_figure, save_figure

N_FRAMES = 12


def _tooth(x0: float, lift: float) -> np.ndarray:
    """A trapezoidal FS tooth outline (root, flank, tip, flank, root), 41 points."""
    xs = np.array([-0.2, -0.12, -0.05, 0.05, 0.12, 0.2]) + x0
    ys = np.array([25.45, 25.47, 25.82, 25.82, 25.47, 25.45]) + lift
    t = np.linspace(0, len(xs) - 1, 41)
    return np.stack([np.interp(t, np.arange(len(xs)), xs),
                     np.interp(t, np.arange(len(ys)), ys)], axis=1)


@pytest.fixture(scope="module")
def scene_inputs():
    """Frames as the mesh check hands them over (three sections, CS outline, FS teeth -1..1
    per frame), and a mesh check whose middle section penetrates near the major axis."""
    phi = np.linspace(-0.6, 0.6, N_FRAMES)
    x = np.linspace(-0.6, 0.6, 241)
    cs = np.stack([x, 25.80 + 0.12 * np.cos(2 * np.pi * x / 0.4)], axis=1)
    fs = []
    for sec in range(3):
        teeth = []
        for k in (-1, 0, 1):
            teeth.append(np.stack([_tooth(0.4 * k + 0.08 * p, -0.3 * abs(p) + 0.01 * sec)
                                   for p in phi]))
        fs.append(teeth)
    frames = {"phi": phi, "sections": ["front", "middle", "rear"], "z": [0.0, 5.0, 10.0],
              "factors": [1.0909, 1.0, 0.9091], "cs": [cs] * 3, "fs": fs}
    teeth = np.arange(-2, 3)
    grid = phi[None, :] + 0.0 * teeth[:, None]                      # (teeth, angles)
    right = 1e-3 * np.abs(grid)[None].repeat(3, axis=0) + 2e-4
    left = right.copy()
    right[1] -= 4e-4                                                # middle: penetrates
    pc = SimpleNamespace(phi=grid, right=right, left=left,
                         min_clearance=np.minimum(right, left).min(axis=(1, 2)))
    return frames, pc


@pytest.fixture(scope="module")
def drawn(scene_inputs):
    frames, pc = scene_inputs
    fast_scene = ma.MeshScene(frames, pc, "Teeth in mesh over one lobe: test")
    fast = list(ma.animation_frames(fast_scene))
    full_scene = ma.MeshScene(frames, pc, "Teeth in mesh over one lobe: test")
    full = list(ma.animation_frames(full_scene, full_redraw=True))
    return fast_scene, fast, full


def test_the_scene_shows_the_penetrating_section_with_its_captions(drawn):
    scene, fast, _ = drawn
    assert scene.s == 1 and len(scene) == N_FRAMES
    red = [f for f in range(N_FRAMES) if scene.values[f][1] < 0]
    assert red and len(red) < N_FRAMES
    for f in range(N_FRAMES):
        text = scene.caption(f)
        assert text.startswith("tooth 0 at ") and "\u00b0 from the major axis" in text
        assert text.count("\u00b5m") == 2 and " um" not in text
        assert ("(red: penetration)" in text) == (f in red)


def test_the_fast_frames_are_the_full_redraws(drawn):
    _, fast, full = drawn
    assert len(fast) == len(full) == N_FRAMES
    for a, b in zip(fast, full):
        assert a.shape == b.shape == (302, 648, 4)
        d = np.abs(a[..., :3].astype(int) - b[..., :3].astype(int))
        assert d.mean() < 0.05
        assert (d.max(axis=2) > 64).mean() < 2e-4


def test_the_teeth_move_and_the_still_parts_hold_still(drawn):
    scene, fast, _ = drawn
    fig = scene.fig
    h = fast[0].shape[0]

    def rows_cols(ax):
        b = ax.get_window_extent()
        return (slice(int(h - b.y1) + 2, int(h - b.y0) - 2), slice(int(b.x0) + 2, int(b.x1) - 2))

    left = rows_cols(scene.ax)
    changed = [np.abs(fast[0][left].astype(int) - fast[f][left].astype(int)).max(axis=2) > 0
               for f in (N_FRAMES // 2, N_FRAMES - 1)]
    assert all(c.sum() > 200 for c in changed)            # the teeth moved in the CS section
    # the figure's title and the axes' titles are the same pixels in every frame
    top = int(h - max(scene.ax.get_window_extent().y1, scene.bx.get_window_extent().y1))
    for im in fast[1:]:
        assert np.array_equal(im[:top], fast[0][:top])
    assert (fast[0][:top, :, :3] < 128).any()              # and there is text there
    assert fig.texts or fig._suptitle is not None


def _near(image: np.ndarray, colour, tol: int = 12) -> int:
    c = np.array([int(round(v * 255)) for v in colour])
    return int((np.abs(image[..., :3].astype(int) - c).max(axis=2) <= tol).sum())


def test_tooth_zero_turns_red_where_it_penetrates(drawn):
    from matplotlib.colors import to_rgb

    scene, fast, _ = drawn
    red, blue = to_rgb("C3"), to_rgb("C0")
    pale = tuple(0.55 * c + 0.45 for c in blue)             # teeth -1 and 1, alpha 0.55
    for f in range(N_FRAMES):
        penetrates = scene.values[f][1] < 0
        assert (_near(fast[f], red) > 30) == penetrates
        assert (_near(fast[f], blue) > 30) != penetrates
        assert _near(fast[f], pale) > 30                    # the other teeth stay blue


def test_the_gif_has_every_frame_at_the_figure_size(tmp_path, scene_inputs, drawn):
    frames, pc = scene_inputs
    path = ma.write_animation(frames, pc, tmp_path / "mesh_animation.gif",
                              "Teeth in mesh over one lobe: test", fps=8)
    _, fast, _ = drawn
    gif = Image.open(path)
    assert gif.format == "GIF" and gif.n_frames == N_FRAMES
    assert gif.size == (648, 302)
    assert gif.info.get("loop") == 0 and gif.info.get("duration") in (120, 125)
    errors = []
    for f in range(N_FRAMES):
        gif.seek(f)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
        errors.append(np.abs(rgb - fast[f][..., :3]).mean())
    # one palette for all frames, with the pure colours of the lines in it
    assert max(errors) < 0.5


def test_the_palette_holds_the_given_colours_and_maps_each_to_itself():
    rng = np.random.default_rng(1)
    img = np.full((40, 60, 4), 255, np.uint8)
    img[10:20, 10:50, :3] = rng.integers(0, 256, (10, 40, 3))
    keys = ma._keys(img)
    red = (214 / 255, 39 / 255, 40 / 255)
    pal = ma.gif_palette([keys], colours=[red], size=64)
    assert pal.shape == (64, 3) and tuple(pal[0]) == (214, 39, 40)
    assert [255, 255, 255] in pal.tolist()
    index = ma.PaletteIndex(pal)
    idx = index(keys)
    assert idx.max() < 64
    assert (pal[idx][0, 0] == 255).all()                   # white stays white
    probe = np.zeros((1, 1, 4), np.uint8)
    probe[0, 0] = (214, 39, 40, 255)
    assert tuple(pal[index(ma._keys(probe))[0, 0]]) == (214, 39, 40)


def test_save_figure_writes_what_savefig_writes(tmp_path):
    fig = new_figure((4, 3), 110)
    ax = fig.subplots()
    ax.plot([0, 1, 2], [0, 1, 0], "o-", color="C0", label="a line")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [\u00b5m]")
    ax.set_title("a title")
    ax.legend()
    fig.tight_layout()
    ref = tmp_path / "ref.png"
    fig.savefig(ref, dpi=110)
    out = save_figure(fig, tmp_path / "fast.png", dpi=110)
    a = Image.open(out)
    b = Image.open(ref)
    assert a.mode == "RGB" and a.size == b.size == (440, 330)
    assert round(a.info["dpi"][0]) == 110
    assert np.array_equal(np.asarray(a), np.asarray(b.convert("RGB")))
