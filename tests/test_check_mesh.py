"""Issue 4: the 3D trimesh/fcl check agrees with the exact 2D engine (reduced angle set)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("trimesh")
pytest.importorskip("fcl")

from gearcad.checks.clearance import ClearanceEngine  # noqa: E402
from gearcad.core.kinematics import make_kinematics  # noqa: E402
from gearcad.checks.interference_3d import DEFAULT_TOL, build_meshes, check_3d  # noqa: E402


@pytest.fixture(scope="module")
def models(engine):
    return build_meshes(engine, DEFAULT_TOL)


def test_meshes_are_watertight_and_fine(models):
    assert models.fs_right.is_watertight and models.fs_left.is_watertight
    assert models.cs.is_watertight and models.cs_local.is_watertight
    assert models.tol <= 5e-5                      # resolves well below a micrometre


def test_2d_and_3d_agree_on_the_reference(engine, models):
    teeth = np.r_[0:13, 148:160]                   # the working zone around the major axis
    theta = np.array([0.0, 0.011, 0.023])
    r = check_3d(engine, teeth=teeth, theta=theta, tol=DEFAULT_TOL, models=models)
    assert r["pairs"] >= 60
    band = r["band"]
    c2, c3 = r["clearance_2d"], r["clearance_3d"]
    hit = r["collide_3d"]
    # every verdict agrees outside the chord band; inside it a disagreement is tessellation
    assert r["unexplained"] == 0
    assert not np.any(hit & (c2 > band))
    assert not np.any(~hit & (c2 < -band))
    # where both are clear, the distances agree to the chord band
    clear = ~hit & (c2 >= 0)
    assert np.abs(c3 - c2)[clear].max() <= band + 1e-9
    # measured depths never exceed the exact ones by more than the band
    assert np.all(-c3[hit] <= np.maximum(-c2[hit], 0) + band + 1e-9)


def test_3d_sees_the_interference_of_a_deeper_deformation(reference_design, exact_analysis):
    a = exact_analysis
    deeper = dataclasses.replace(reference_design, w0=1.03 * reference_design.w0)
    eng = ClearanceEngine(a.profile, a.cs, make_kinematics(deeper, "exact"))
    r = check_3d(eng, teeth=np.arange(0, 4), theta=np.array([0.0]), tol=DEFAULT_TOL)
    c2, hit = r["clearance_2d"], r["collide_3d"]
    deep = c2 < -r["band"]
    assert deep.any() and np.all(hit[deep])
    assert -r["clearance_3d"][deep].min() > 1e-3       # micrometres deep in 3D as well
