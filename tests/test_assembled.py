"""The assembly as it runs (WG angle 0): the deformed FS rim is a valid solid, its distance to
the CS measured by the CAD kernel (BRepExtrema) is the 2D check's clearance, and the cam and
bearing sit inside the deformed bore instead of overlapping the round one."""

from __future__ import annotations


import numpy as np
import pytest

pytest.importorskip("build123d")

from gearcad.checks.clearance import sweep  # noqa: E402
from gearcad.solids.assembled import kernel_distances, meshing_assembly, write_meshing  # noqa: E402
from gearcad.solids.build import make_parts  # noqa: E402
from gearcad.solids.kernel import check_valid  # noqa: E402


@pytest.fixture(scope="module")
def built(reference_design, exact_analysis):
    dims, parts, _, _ = make_parts(reference_design, exact_analysis, None)
    return dims, parts, meshing_assembly(exact_analysis, dims, parts)


def _bottom_face(shape):
    """The planar faces at z = 0 (the part's plan; a toothed end face comes in sectors), as one
    compound."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS, TopoDS_Compound

    out, builder, found = TopoDS_Compound(), BRep_Builder(), 0
    builder.MakeCompound(out)
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        f = TopoDS.Face(ex.Current())
        s = BRepAdaptor_Surface(f)
        if s.GetType() == GeomAbs_Plane and abs(s.Plane().Axis().Direction().Z()) > 0.5:
            from OCP.BRepGProp import BRepGProp
            from OCP.GProp import GProp_GProps

            g = GProp_GProps()
            BRepGProp.SurfaceProperties_s(f, g)
            if abs(g.CentreOfMass().Z()) < 1e-9:
                builder.Add(out, f)
                found += 1
        ex.Next()
    assert found, "no face at z = 0"
    return out


def _common_area(a, b) -> float:
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    op = BRepAlgoAPI_Common(_bottom_face(a), _bottom_face(b))
    op.Build()
    assert op.IsDone()
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(op.Shape(), g)
    return g.Mass()


def test_deformed_rim_is_valid_and_keeps_its_material(built, reference_design):
    dims, parts, asm = built
    assert check_valid(asm.rim, "deformed rim") > 0
    assert check_valid(asm.body, "round body") > 0
    # rigid teeth on an inextensible neutral curve: the rim's material is nearly the round
    # rim's (the bore offset of a curve of the same length differs only to second order)
    f = dims.flexspline
    round_rim = parts["flexspline"].rim.plan.outline_area * f.face_width
    assert asm.rim_volume == pytest.approx(round_rim, rel=2e-3)


def test_kernel_distance_to_the_cs_is_the_2d_clearance(built, reference_design, engine):
    dims, parts, asm = built
    d = reference_design
    teeth = np.arange(d.z1)
    c2d = sweep(engine, 1, teeth).both[:, 0]              # WG angle 0
    kd = kernel_distances(asm.rim, parts["circular_spline"].wrapped, d, teeth)
    k = np.array([kd[int(i)] for i in teeth])
    tol = max(f.max_deviation for f in (engine.cs.concave, engine.cs.convex) if f is not None)
    # the whole rim against the CS: the smallest distance over every tooth
    assert abs(k.min() - max(0.0, c2d.min())) <= tol + 0.5e-3
    # tooth by tooth where they clear and mesh: the same number (an independent computation,
    # B-rep extrema against the 2D engine)
    m = (c2d > 1e-5) & (c2d < 5e-3)
    assert m.sum() >= 10
    assert np.max(np.abs(k[m] - c2d[m])) < 1e-5
    # where the 2D check finds penetration, the solids touch (the kernel's distance is zero to
    # rounding: 1e-15 mm is seen)
    assert np.all(k[c2d < 0] <= 1e-12)


def test_cam_and_bearing_sit_in_the_deformed_bore(built):
    dims, parts, asm = built
    wg = parts["wave_generator"]
    assert dims.wave_generator.width <= dims.flexspline.face_width  # the WG stays in the rim
    assert _common_area(wg.bearing.wrapped, asm.rim) < 1e-9
    assert _common_area(wg.cam.wrapped, asm.rim) < 1e-9
    # against the round, as-manufactured FS the bearing ring overlaps the bore
    assert _common_area(wg.bearing.wrapped, parts["flexspline"].wrapped) > 1.0


def test_meshing_files(built, tmp_path):
    import trimesh

    dims, parts, asm = built
    files = write_meshing(asm, tmp_path)
    step = files["assembly_meshing.step"].read_text(errors="replace")
    assert step.startswith("ISO-10303-21") and "flexspline_rim_deformed" in step
    scene = trimesh.load(files["assembly_meshing.glb"], force="scene")
    assert len(scene.geometry) >= 4
    lo, hi = scene.bounds * 1e3            # glTF lengths are metres
    r_out = dims.circular_spline.outer_diameter / 2
    assert max(abs(lo[0]), hi[0], abs(lo[1]), hi[1]) == pytest.approx(r_out, rel=1e-2)
    # read back part by part (faces joined at their edges), every part's mesh is closed
    from gearcad.pictures.render import load_meshes

    back = load_meshes([files["assembly_meshing.glb"]])
    assert {n for n, _, _ in back} >= {"flexspline_rim_deformed", "circular_spline",
                                        "wave_generator_cam"}
    assert all(m.is_watertight for _, m, _ in back)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["assembly_meshing.glb",
                                                          "assembly_meshing.step"]
    # the parts themselves stay unparented (the meshing assembly holds copies)
    assert parts["circular_spline"].parent is None and parts["wave_generator"].cam.parent \
        is parts["wave_generator"]
