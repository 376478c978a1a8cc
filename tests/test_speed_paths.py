"""The fast paths of the main job give the results of the reference paths they replace.

- 3D check: each placed half-tooth against the ring piece of its own space, fcl objects built
  once, lateral faces only, depths by 2D signed distance; against the whole ring through
  trimesh (the reference), on the reference design and on two interfering cases (the nominal
  CS against a 3 % larger w0, and a three-lobe design), and against the exact 2D engine.
- Solids: the toothed caps in sectors against caps of one face (same volume, same lateral
  faces, valid), and the STEP files without p-curves read back to the same valid solid.
- Exports shared with a forked process: the same files as in one process.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("trimesh")
pytest.importorskip("fcl")

from gearcad.checks.clearance import ClearanceEngine  # noqa: E402
from gearcad.checks.interference_3d import DEFAULT_TOL, build_meshes, check_3d  # noqa: E402
from gearcad.core.kinematics import make_kinematics  # noqa: E402


@pytest.fixture(scope="module")
def three_lobe_engine(reference_design):
    from gearcad.core.analysis import analyze

    d = dataclasses.replace(reference_design, name="three-lobe", lobes=3, z2=163)
    a = analyze(d)
    return ClearanceEngine(a.profile, a.cs, make_kinematics(d, "exact"))


@pytest.fixture(scope="module")
def deeper_engine(reference_design, exact_analysis):
    """The nominal CS against a flexspline deformed 3 % deeper (interferes)."""
    a = exact_analysis
    deeper = dataclasses.replace(reference_design, w0=1.03 * reference_design.w0)
    return ClearanceEngine(a.profile, a.cs, make_kinematics(deeper, "exact"))


def _case(request, name):
    return {"reference": "engine", "deeper_w0": "deeper_engine",
            "three_lobes": "three_lobe_engine"}[name]


@pytest.mark.parametrize("name", ["reference", "deeper_w0", "three_lobes"])
def test_3d_piece_method_equals_the_whole_ring(request, name):
    eng = request.getfixturevalue(_case(request, name))
    d = eng.design
    teeth = np.r_[0:6, d.z1 - 6:d.z1]
    theta = np.array([0.0, 0.013])
    models = build_meshes(eng, DEFAULT_TOL, ring=True)
    fast = check_3d(eng, teeth=teeth, theta=theta, models=models)
    ref = check_3d(eng, teeth=teeth, theta=theta, models=models, method="ring")
    assert fast["method"] == "local" and ref["method"] == "ring"
    assert fast["pairs"] == ref["pairs"] >= 15
    hit = fast["collide_3d"]
    np.testing.assert_array_equal(hit, ref["collide_3d"])
    # clear pairs: the same fcl distances (where the engine models the rim per pose, the fast
    # path chords the flank to the root point and the rim beyond it apart: nanometres)
    same = 1e-12 if not hasattr(eng, "rim") else fast["band"] / 4
    np.testing.assert_allclose(fast["clearance_3d"][~hit], ref["clearance_3d"][~hit], rtol=0,
                               atol=same)
    # colliding pairs: the deepest FS vertex inside the ring piece, by brute force over the
    # outline's segments; trimesh's signed distance (the reference) misses it by a few nm on
    # the long thin side triangles, well inside the chord band
    brute = _brute_depths(eng, models, fast)
    np.testing.assert_allclose(-fast["clearance_3d"][hit], brute[hit], rtol=0, atol=same)
    assert np.abs(fast["clearance_3d"] - ref["clearance_3d"]).max() <= fast["band"] / 4
    assert fast["unexplained"] == ref["unexplained"] == 0
    assert len(fast["disagreements"]) == len(ref["disagreements"])
    if name != "reference":
        deep = fast["clearance_2d"] < -fast["band"]
        assert deep.any() and np.all(fast["collide_3d"][deep])


def _brute_depths(eng, models, r) -> np.ndarray:
    """Per placement and flank: the largest distance to the ring piece's outline of a placed
    half-tooth vertex inside it (plain numpy over all segments), 0 where none is inside."""
    from matplotlib.path import Path as MPath

    from gearcad.checks.interference_3d import _side_outlines, _transform

    P = models.cs_local_outline
    A, B = P, np.roll(P, -1, axis=0)
    ab = B - A
    inside_test = MPath(np.vstack([P, P[:1]]), closed=True)
    pose = eng.poses(r["phi"])
    out = np.zeros((len(r["phi"]), 2))
    for k in range(len(r["phi"])):
        T = _transform(pose.psi[k], pose.o2[0, k], pose.o2[1, k], 0.0)
        outlines = (_side_outlines(eng, float(r["phi"][k]), models.tol)
                    if hasattr(eng, "side_at") else (models.fs_right_xy, models.fs_left_xy))
        for j, xy in enumerate(outlines):
            v = xy @ T[:2, :2].T + T[:2, 3]
            v = v[inside_test.contains_points(v)]
            for p in v:
                t = np.clip(((p - A) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
                out[k, j] = max(out[k, j], np.hypot(*(p - (A + t[:, None] * ab)).T).min())
    return out


@pytest.mark.parametrize("name", ["reference", "deeper_w0", "three_lobes"])
def test_3d_check_at_default_resolution_agrees_with_the_2d_engine(request, name):

    eng = request.getfixturevalue(_case(request, name))
    r = check_3d(eng, angles=37, tol=DEFAULT_TOL)
    c2, c3, hit, band = r["clearance_2d"], r["clearance_3d"], r["collide_3d"], r["band"]
    assert r["pairs"] > 100
    assert r["unexplained"] == 0 and "not explained" not in r["agreement"]
    assert f"{2 * r['pairs'] - int(((c2 < 0) != hit).sum())} of {2 * r['pairs']}" \
        in r["agreement"]
    assert not np.any(hit & (c2 > band)) and not np.any(~hit & (c2 < -band))
    clear = ~hit & (c2 >= 0)
    assert np.abs(c3 - c2)[clear].max() <= band + 1e-9
    # a measured depth never exceeds the exact one by more than the band
    assert np.all(-c3[hit] <= np.maximum(-c2[hit], 0) + band + 1e-9)
    if name != "reference":
        assert r["collisions_3d"] > 0 and (c2 < -band).sum() > 0


# ----------------------------------------------------------------------------------------------
# solids


def _face_kinds(shape):
    from collections import Counter

    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = Counter()
    ex = TopExp_Explorer(shape.wrapped, TopAbs_FACE)
    while ex.More():
        s = BRepAdaptor_Surface(TopoDS.Face(ex.Current()))
        if s.GetType() == GeomAbs_Plane:
            out["cap" if abs(s.Plane().Axis().Direction().Z()) > 0.5 else "plane"] += 1
        else:
            out[str(s.GetType()).rsplit("_", 1)[-1]] += 1
        ex.Next()
    return out


@pytest.fixture(scope="module")
def cs_both(exact_analysis, reference_design):
    pytest.importorskip("build123d")
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import CircularSpline, FlexsplineRim

    dims = part_dims(reference_design, exact_analysis)
    return {"cs": (CircularSpline(exact_analysis, dims.circular_spline),
                   CircularSpline(exact_analysis, dims.circular_spline, sectors=False)),
            "rim": (FlexsplineRim(exact_analysis, dims.flexspline),
                    FlexsplineRim(exact_analysis, dims.flexspline, sectors=False))}


@pytest.mark.parametrize("which", ["cs", "rim"])
def test_caps_in_sectors_give_the_same_solid(cs_both, which):
    new, old = cs_both[which]
    assert new.is_valid and old.is_valid
    assert new.volume_brep == pytest.approx(old.volume_brep, rel=1e-12)
    assert new.area == pytest.approx(old.area, rel=1e-12)
    kn, ko = _face_kinds(new), _face_kinds(old)
    # the lateral tooth faces are the same; each cap became sectors of about ten teeth
    n = round(new.z / 10)
    assert ko["cap"] == 2 and kn["cap"] == 2 * n
    # the plain circle (bore or outer diameter) became n faces, nothing else changed
    assert kn["Cylinder"] == ko["Cylinder"] + n - 1
    assert kn["plane"] == ko["plane"]
    bn, bo = new.bounding_box(), old.bounding_box()
    assert np.allclose([bn.min.X, bn.min.Y, bn.max.X, bn.max.Y],
                       [bo.min.X, bo.min.Y, bo.max.X, bo.max.Y], atol=1e-9)


def test_light_step_reads_back_to_the_same_valid_solid(cs_both, tmp_path):
    from build123d import import_step
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader

    from gearcad.solids.export import export_step

    new, old = cs_both["cs"]
    light, heavy = tmp_path / "light.step", tmp_path / "heavy.step"
    export_step(new, light)
    export_step(old, heavy, pcurves=True)
    assert "PCURVE" not in light.read_text() and "PCURVE" in heavy.read_text()
    assert light.stat().st_size < 0.5 * heavy.stat().st_size
    back = import_step(light)
    assert all(s.is_valid for s in back.solids()) and len(back.solids()) == 1
    assert back.volume == pytest.approx(new.volume_brep, rel=1e-6)
    r = STEPControl_Reader()
    assert r.ReadFile(str(light)) == IFSelect_RetDone
    r.TransferRoots()
    from gearcad.solids.kernel import volume

    assert volume(r.OneShape()) == pytest.approx(old.volume_brep, rel=1e-6)


def test_gmsh_reads_the_light_step(cs_both, tmp_path):
    gmsh = pytest.importorskip("gmsh")
    from gearcad.solids.export import export_step

    new, _ = cs_both["rim"]
    path = export_step(new, tmp_path / "rim.step")
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.importShapes(str(path))
        gmsh.model.occ.synchronize()
        vols = gmsh.model.getEntities(3)
        assert len(vols) == 1
        assert gmsh.model.occ.getMass(*vols[0]) == pytest.approx(new.volume_brep, rel=1e-6)
    finally:
        gmsh.finalize()


def _step_text(data: bytes) -> list:
    """The entities of a STEP file as a sorted list, with the entity numbers and the
    assembly occurrence labels taken out: OCCT numbers the occurrences on from every earlier
    write in the process (a static counter), and it writes the colour presentations in an
    order of its own, so only those may differ between two processes."""
    import re

    flat = re.sub(rb"\s+", b"", data.split(b"DATA;", 1)[1])
    flat = re.sub(rb"NEXT_ASSEMBLY_USAGE_OCCURRENCE\('\d+'", b"NAUO('#'", flat)
    return sorted(re.sub(rb"#\d+", b"#", e) for e in flat.split(b";"))


def test_exports_shared_with_a_fork_are_the_same_files(reference_design, exact_analysis,
                                                       tmp_path):
    pytest.importorskip("build123d")
    from gearcad.solids.build import build_all, make_parts

    built = make_parts(reference_design, exact_analysis, None)
    out = {}
    for parallel in (True, False):
        d = tmp_path / str(parallel) / reference_design.name
        build_all(reference_design, exact_analysis, d, formats=("step", "dxf"), progress=None,
                  built=built, parallel=parallel)
        out[parallel] = d
    names = sorted(p.name for p in out[True].iterdir())
    assert names == sorted(p.name for p in out[False].iterdir())
    assert not list(tmp_path.rglob("*.tmp"))
    for n in names:
        a, b = (out[True] / n).read_bytes(), (out[False] / n).read_bytes()
        if n == "design.json":
            import json

            ja, jb = json.loads(a), json.loads(b)
            ja.pop("timings_s"), jb.pop("timings_s")
            assert ja == jb
        elif n == "profiles.dxf":          # the header carries the time of writing
            from gearcad.solids.export import read_dxf_chains

            ca, cb = read_dxf_chains(out[True] / n), read_dxf_chains(out[False] / n)
            for layer in ca:
                assert ca[layer]["n"] == cb[layer]["n"]
                assert all(np.array_equal(p, q) for sa, sb in
                           zip(ca[layer]["segments"], cb[layer]["segments"])
                           for p, q in zip(sa, sb))
        elif n.endswith(".step"):
            # OCCT numbers the assembly occurrences on from every earlier write in the
            # process (a static counter), so only those labels (and the line breaks after
            # them) may differ
            assert _step_text(a) == _step_text(b), n
        else:
            assert a == b, n
