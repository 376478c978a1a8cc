"""Tooth modifications: the [modification] keys, the exact modified sections, the automatic
axial law judged by the 2D engine per section, and the lofted flexspline rim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcad.core.errors import DesignError

REF_MOD = {"axial": "auto", "backlash_allowance": 2.0, "tip_relief": 1.0,
           "tip_relief_length": 30.0}


@pytest.fixture(scope="module")
def modified(reference_design, exact_analysis):
    """The reference with the automatic law: design, analysis (the CS is the nominal one),
    resolved modification."""
    from dataclasses import replace

    from gearcad.checks.axial import resolved_for, with_resolved_modification

    d = reference_design.replace(modification=REF_MOD)
    a = with_resolved_modification(replace(exact_analysis, design=d))
    return d, a, resolved_for(a)


@pytest.mark.parametrize("mod, key", [
    ({"tip_relief": 1.0, "tip_relief_length": 900.0}, "modification.tip_relief_length"),
    ({"axial": "linear", "thinning_front": 60.0}, "modification.thinning_front"),
    ({"axial": "auto", "backlash_allowance": 150.0}, "modification.backlash_allowance"),
    ({"axial": "taper"}, "modification.axial"),
])
def test_invalid_modifications_are_one_line_errors(reference_design, mod, key):
    with pytest.raises(DesignError) as err:
        reference_design.replace(modification=mod)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(key), msg


def test_without_axial_law_the_front_interferes_as_before(reference_design, exact_analysis):
    from gearcad.checks.axial import section_clearance
    from gearcad.checks.coning import coning_factors

    f = coning_factors(reference_design)[0]
    c = section_clearance(reference_design, exact_analysis.cs, exact_analysis.profile, f)
    assert c["min_clearance"] == pytest.approx(-13.74e-3, abs=0.05e-3)
    assert abs(c["worst_phi"]) < 0.1          # near the major axis


def test_backlash_allowance_is_a_normal_offset_of_the_flanks(reference_design, exact_analysis):
    from gearcad.checks.axial import section_engine
    from gearcad.core.modification import ModifiedProfile

    d, a = reference_design, exact_analysis
    phi = 2 * math.pi * np.arange(4) / d.z1
    e0 = section_engine(d, a.cs, a.profile, 1.0)
    e2 = section_engine(d, a.cs, ModifiedProfile.of_section(d.tooth, d.module, thinning=2e-3),
                        1.0)
    b0, b2 = e0.backlash(phi), e2.backlash(phi)
    np.testing.assert_allclose(b2["clearance_right"] - b0["clearance_right"], 2e-3, atol=5e-5)
    lo, hi = e0.kin.lobe
    grid = np.linspace(lo, hi, 721, endpoint=False)
    m0 = min(x.min() for x in e0.clearance(grid))
    m2 = min(x.min() for x in e2.clearance(grid))
    assert m2 - m0 == pytest.approx(2e-3, abs=0.1e-3)


def test_tip_relief_removes_the_tip_corner_touch_only(reference_design, exact_analysis):
    from gearcad.checks.axial import section_engine
    from gearcad.core.modification import ModifiedProfile

    d, a = reference_design, exact_analysis
    e0 = section_engine(d, a.cs, a.profile, 1.0)
    er = section_engine(d, a.cs, ModifiedProfile.of_section(d.tooth, d.module,
                                                            relief=(1e-3, 30e-3)), 1.0)
    lo, hi = e0.kin.lobe
    grid = np.linspace(lo, hi, 721, endpoint=False)
    r0, l0 = e0.clearance(grid)
    rr, lr = er.clearance(grid)
    corner = np.argmin(l0)                       # the tip-corner touch of the reference
    assert l0[corner] < -0.05e-3 and lr[corner] > l0[corner] + 0.5e-3
    # away from the corner the flank meshes exactly as before
    same = (np.abs(r0 - rr) < 1e-12)
    assert same.mean() > 0.5
    k = np.argmin(np.where(same, r0, np.inf))
    assert rr[k] == r0[k]


def test_auto_law_meshes_every_section_of_the_reference(modified):
    from gearcad.checks.axial import axial_table

    d, a, (mod, how, _) = modified
    law = mod.law
    assert law.shift_front < 0 and law.shift_rear < 0     # both ends move inward: no one taper
    table = axial_table(d, a.cs, mod, levels=5)
    worst = min(r["min_clearance_um"] for r in table)
    assert worst >= how["target"] * 1e3 - 0.05 and worst > 1.8
    assert abs(law.taper_angles_deg()["front"]) < 1.0


def test_auto_law_meshes_a_three_lobe_design():
    from designs import make_template

    from gearcad.checks.axial import axial_table, resolved
    from gearcad.core.analysis import analyze
    from gearcad.core.design import design_from_dict

    t = make_template(25, 100, 3, "cosine", 1.0, name="three-lobe")
    t["modification"] = {"axial": "auto", "backlash_allowance": 2.0}
    d = design_from_dict(t)
    a = analyze(d, "exact", "envelope", 401)
    mod, how = resolved(d, a.cs, angles=61)
    table = axial_table(d, a.cs, mod, levels=3, angles=61)
    assert min(r["min_clearance_um"] for r in table) >= how["target"] * 1e3 - 0.1


@pytest.fixture(scope="module")
def lofted(modified, tmp_path_factory):
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims
    from gearcad.solids.export import export_step

    d, a, _ = modified
    dims = part_dims(d, a).flexspline
    rim = P.FlexsplineRim(a, dims, check=True)
    return dims, rim, export_step(rim, tmp_path_factory.mktemp("rim") / "rim.step")


def test_lofted_rim_is_made_of_exact_faces(lofted):
    """Between two sections every flank piece of the modified rim is a surface of linear
    extrusion (an arc) or a plane (a line), every tip and root circle a surface of revolution;
    no B-spline surface, and no boolean seam: the lateral faces are the 2 x 10 pieces of each
    tooth."""
    from collections import Counter

    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    kinds = Counter()
    ex = TopExp_Explorer(lofted[1].wrapped, TopAbs_FACE)
    while ex.More():
        kinds[str(BRepAdaptor_Surface(TopoDS.Face(ex.Current())).GetType()).split("_")[-1]] += 1
        ex.Next()
    assert kinds["SurfaceOfExtrusion"] == 2 * 160 * 4
    assert kinds["SurfaceOfRevolution"] == 2 * 160 * 2
    assert kinds["Cylinder"] == 1                       # the bore
    assert set(kinds) == {"SurfaceOfExtrusion", "SurfaceOfRevolution", "Cylinder", "Plane"}


def test_lofted_rim_step_size(lofted):
    """3 sections x 10 pieces of 160 teeth: about 8,000 edges and 3,200 lateral faces, 4.8 MB
    as the translator writes them, below 3 MB with each geometric record written once."""
    assert lofted[2].stat().st_size < 3e6


def test_lofted_rim_carries_the_law(modified, lofted):
    from OCP.BRepCheck import BRepCheck_Analyzer

    from gearcad.solids.kernel import volume
    from build123d import import_step

    d, a, (mod, _, _) = modified
    dims, rim, path = lofted
    assert rim.volume_brep == pytest.approx(rim.volume_sections, rel=1e-9)
    read = import_step(str(path))            # build123d's reader (OCCT underneath)
    assert read.is_valid
    shape = read.wrapped
    assert BRepCheck_Analyzer(shape).IsValid()
    assert volume(shape) == pytest.approx(rim.volume_sections, rel=1e-6)
    # tip radius at each end face: the nominal section's changed by the law's end value
    nominal = rim.sections[1]["tip_radius"]
    ends = mod.law.end_values
    for z, want in ((0.0, ends["shift_front"]), (dims.face_width, ends["shift_rear"])):
        r = _cap_tip_radius(shape, z)
        assert r - nominal == pytest.approx(want, abs=1e-4)


def test_modified_flexspline_joins_rim_and_body_without_a_boolean(modified, lofted, tmp_path):
    """The modified FS is one closed shell of the rim's exact faces and the cup body's faces
    (the body's end face at the rim's rear end left out, the bore continued to the front):
    valid, of the rim's volume (Simpson's rule of the sections) plus the body's, no face of
    the rim split by a fuse, and its STL watertight."""
    import trimesh

    from gearcad.solids import kernel as K
    from gearcad.solids import parts as P
    from gearcad.solids.export import export_stl

    _, a, _ = modified
    dims, rim, _ = lofted
    fs = P.Flexspline(a, dims)
    assert fs.is_valid
    body = K.single_solid(K.revolve(K.xz_profile_face(P._fs_body_profile(dims))), "body")
    holes = K.cylinders(P.bolt_centers(dims.bolt_count, dims.bolt_circle_diameter),
                        dims.bolt_hole_diameter / 2, dims.length - dims.hub_thickness - 1.0,
                        dims.hub_thickness + 2.0)
    body = K.cut(body, holes)
    assert fs.volume_brep == pytest.approx(rim.volume_sections + K.volume(body), rel=1e-9)
    # the rim's lateral faces are in the part as built (the same shapes)
    lateral = set(map(hash, fs.rim.rim_faces.lateral))
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    ex, found = TopExp_Explorer(fs.wrapped, TopAbs_FACE), 0
    while ex.More():
        found += hash(ex.Current()) in lateral
        ex.Next()
    assert found == len(lateral) == 2 * 160 * 10
    # the band the STL export meshes finely takes the root and tip over every section: all
    # the rim's lateral faces (root circles and concave flanks 27 um below the nominal root
    # at the front end included) are in it
    from gearcad.solids.build import fs_band
    from gearcad.solids.export import tooth_faces

    band = fs_band(fs, _Dims(dims))
    assert band[0] < min(s["root_radius"] for s in rim.sections)
    fine = set(map(hash, tooth_faces(fs.wrapped, *band)))
    assert lateral <= fine
    mesh = trimesh.load(export_stl(fs, tmp_path / "flexspline.stl", band))
    assert mesh.is_watertight
    assert abs(mesh.volume - fs.volume_brep) / fs.volume_brep < 1e-4


class _Dims:
    """The part dimensions as the STL export reads them (``dims.flexspline``)."""

    def __init__(self, fs_dims):
        self.flexspline = fs_dims


def _cap_tip_radius(shape, z: float) -> float:
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    ex = TopExp_Explorer(shape, TopAbs_VERTEX)
    best = 0.0
    while ex.More():
        p = BRep_Tool.Pnt_s(TopoDS.Vertex(ex.Current()))
        if abs(p.Z() - z) < 1e-6:
            best = max(best, math.hypot(p.X(), p.Y()))
        ex.Next()
    return best


def test_the_solids_refuse_an_unresolved_automatic_law(reference_design, exact_analysis):
    """The solids sit below the checks: an ``axial = "auto"`` law must come resolved with the
    analysis (gearcad.analyze does it), else the build stops in one line."""
    from dataclasses import replace

    from gearcad.core.errors import BuildError
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims

    d = reference_design.replace(modification=REF_MOD)
    a = replace(exact_analysis, design=d)
    with pytest.raises(BuildError, match="modification.axial = 'auto'"):
        P.FlexsplineRim(a, part_dims(d, a).flexspline, check=False)


def test_check_of_a_modified_design_judges_each_section_with_its_tooth(modified, lofted,
                                                                      tmp_path):
    """``gearcad check`` on a template with ``axial = "auto"`` (it used to stop with "the law
    is computed by the checks"): the 2D engine checks each section with its own modified
    tooth (the values the law was solved with: the axial table at z = 0, b/2, b), the mesh
    check of the lofted rim as built agrees with each within its band, and the set meshes
    where the unmodified reference interferes 13.7 um."""
    from gearcad.checks.axial import axial_table
    from gearcad.checks.pipeline import check_all

    d, a, (mod, how, _) = modified
    # the lofted rim built above is the flexspline the mesh check reads (its toothed band is
    # all the mesh check sections)
    rep = check_all(d, tmp_path, angles=61, progress=None, samples=1001, angles_3d=13,
                    built={"flexspline": lofted[1]})
    s = rep["summary"]
    assert s["verdict"] == "meshes"
    table = axial_table(d, a.cs, mod, levels=3, angles=61)
    rows = s["face_width"]
    assert [r["section"] for r in rows] == ["front", "middle", "rear"]
    for r, t in zip(rows, table):
        assert r["clearance_2d"] * 1e3 == pytest.approx(t["min_clearance_um"], abs=1e-9)
        assert not r["disagrees"], r
        assert abs(r["clearance_mesh"] - r["clearance_2d"]) <= s["band"] + 1e-9
    # the allowance (2 um) opens every section
    assert min(r["clearance_2d"] for r in rows) > 1.5e-3
    # the report states the modification: the law, and the residual clearance per section
    md = rep["modification"]
    assert md["law"]["shift_front_um"] == pytest.approx(mod.law.end_values["shift_front"] * 1e3)
    assert md["margin_um"] == pytest.approx(min(r["min_clearance_um"] for r in md["sections"]))
    assert md["margin_um"] > 1.8 and len(md["sections"]) == 9
    page = (tmp_path / "check" / "report.html").read_text(encoding="utf-8")
    assert "Tooth modification of the flexspline" in page
    assert f"{md['margin_um']:.3f}" in page


def test_design_json_states_the_modification(modified):
    """design.json carries the resolved law in drawing numbers (what the build writes)."""
    from gearcad.solids.build import design_record
    from gearcad.solids.dims import part_dims

    d, a, (mod, _, _) = modified
    rec = design_record(d, a, part_dims(d, a), {n: {} for n in ("flexspline", "circular_spline",
                                                            "wave_generator")},
                        {}, [], (1e-5, 1e-3, 0.1), {})
    m = rec["modification"]
    assert m["axial"] == "auto" and m["backlash_allowance_um"] == pytest.approx(2.0)
    assert m["law"]["shift_rear_um"] == pytest.approx(mod.law.end_values["shift_rear"] * 1e3)
    assert m["law"]["taper_angle_deg"]["front"] == pytest.approx(
        mod.law.taper_angles_deg()["front"])


def test_dxf_carries_each_section_of_the_modified_tooth(modified, tmp_path):
    """profiles.dxf of the modified reference: one closed FS_TOOTH_Z<z> layer per section the
    rim is built through (front end, nominal, rear end); each tooth's tip circle passes
    through its section's tip corner (the relieved, thinned corner of the core's section
    profile, moved along the tooth axis by the law's radial shift at that z), to 1 nm."""
    import ezdxf

    from gearcad.solids.export import export_dxf, read_dxf_chains

    d, a, (mod, _, _) = modified
    path = export_dxf(a, tmp_path / "profiles.dxf")
    chains = read_dxf_chains(path)
    names = sorted(n for n in chains if n.startswith("FS_TOOTH_Z"))
    assert names == ["FS_TOOTH_Z0_000", "FS_TOOTH_Z2_540", "FS_TOOTH_Z5_080"]
    from gearcad.core.modification import section_profile

    msp = ezdxf.readfile(str(path)).modelspace()
    for name in names:
        ch = chains[name]
        assert set(ch["types"]) <= {"ARC", "LINE"} and ch["n"] >= 7
        ends = np.array([q for seg in ch["segments"] for q in seg])
        for q in ends:                                  # one closed chain: ends meet in pairs
            assert (np.hypot(*(ends - q).T) < 1e-9).sum() == 2
        z = float(name[len("FS_TOOTH_Z"):].replace("_", "."))
        prof = section_profile(d, mod, float(mod.zeta(z)))
        corner = prof.tip_corner if getattr(prof, "tip_corner", None) else prof.A
        # the tip circle arc is the one centred on the gear axis with the largest radius
        tip = max(e.dxf.radius for e in msp if e.dxf.layer == name and e.dxftype() == "ARC"
                  and math.hypot(e.dxf.center.x, e.dxf.center.y) < 1e-9)
        assert tip == pytest.approx(math.hypot(corner[0], corner[1] + d.r_m), abs=1e-6)
        if z == 0.0:                    # the front end face: 27 um lower than the nominal
            nominal = section_profile(d, mod, 0.0)
            nc = nominal.tip_corner if getattr(nominal, "tip_corner", None) else nominal.A
            drop = math.hypot(nc[0], nc[1] + d.r_m) - tip
            assert drop == pytest.approx(-mod.section(float(mod.zeta(z)))[0], rel=1e-3)


def test_the_rims_cross_product_is_numpys_to_the_bit():
    """The modified rim's plane normals use a 3-vector cross product of their own: the same
    numbers as np.cross over seeded vectors of every scale, so the faces are the same."""
    from gearcad.solids.modified import _cross

    rng = np.random.default_rng(12)
    a = rng.normal(size=(2000, 3)) * 10.0 ** rng.uniform(-6, 6, (2000, 1))
    b = rng.normal(size=(2000, 3)) * 10.0 ** rng.uniform(-6, 6, (2000, 1))
    for x, y in zip(a, b):
        assert np.array_equal(_cross(x, y), np.cross(x, y))
