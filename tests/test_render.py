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
