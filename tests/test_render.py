"""``gearcad render`` draws a lit mesh (the picture is not blank and the light shades it)."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")


def test_render_box(tmp_path):
    import matplotlib.image as mpimg

    from gearcad.pictures.render import render

    stl = tmp_path / "box.stl"
    trimesh.creation.box((2, 3, 1)).export(stl)
    png = tmp_path / "box.png"
    render([stl], png, title="box")
    img = mpimg.imread(png)[..., :3]
    grey = img.mean(axis=2)
    drawn = grey < 0.97
    assert 0.02 < drawn.mean() < 0.9            # something drawn, not everything
    assert len(np.unique(np.round(grey[drawn], 2))) > 3   # several shades: lit faces


def test_feature_edges_scale_bar_and_flat_shading():
    from gearcad.pictures.render import _feature_edges, _flat_shade, nice_length

    box = trimesh.creation.box((2, 3, 1))
    # a box's twelve edges, not the diagonals that split its faces into triangles
    assert len(_feature_edges(box, np.radians(25))) == 12
    # one shade per planar face: the two triangles of each side agree
    shade = _flat_shade(box, np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]))
    for facet in box.facets:
        assert np.ptp(shade[facet]) == 0
    assert [nice_length(s) for s in (66.8, 2.0, 0.9, 13.0)] == [10, 0.2, 0.1, 2]


def test_gltf_scene_is_read_z_up_in_mm_and_close_up_clips(tmp_path):
    import matplotlib.image as mpimg

    from gearcad.pictures.render import load_meshes, render

    box = trimesh.creation.box((2, 3, 1))
    box.apply_translation((0, 0, 0.5))                 # z = 0 .. 1 mm, z-up
    glb = tmp_path / "box.glb"
    # a glTF file is y-up in metres: store it that way
    m = box.copy()
    m.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    m.apply_scale(1e-3)
    trimesh.Scene(m).export(glb)
    (name, back, _), = load_meshes([glb])
    assert np.allclose(back.bounds, box.bounds, atol=1e-9)
    png = tmp_path / "close.png"
    render([glb], png, elev=-90, azim=90, window=(0.0, 1.2, 1.0))
    img = mpimg.imread(png)[..., :3].mean(axis=2)
    assert (img < 0.97).mean() > 0.3                # the corner of the box fills the window


def test_render_cli_reads_glb_and_refuses_a_false_one(tmp_path, capsys):
    from gearcad.cli import main

    glb = tmp_path / "box.glb"
    box = trimesh.creation.box((2, 3, 1))
    box.apply_scale(1e-3)                              # glTF lengths are metres
    trimesh.Scene(box).export(glb)
    png = tmp_path / "box.png"
    assert main(["render", str(glb), "--png", str(png), "--window", "0", "0", "1"]) == 0
    assert png.is_file()
    bad = tmp_path / "bad.glb"
    bad.write_text("not a glb")
    assert main(["render", str(bad), "--png", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a binary glTF" in err[0]
    assert main(["render", str(glb), "--png", str(png), "--window", "0", "0", "0"]) == 2
