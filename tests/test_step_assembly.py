"""The assembly STEP file composed from the part files, against the one the STEP translator
writes from the parts: the same product tree, names, colours and solids when OCCT's reader
(with names and colours) and gmsh read it back; every entity reference resolves."""

from __future__ import annotations

import re

import pytest

pytest.importorskip("build123d")

from designs import corner_designs  # noqa: E402


@pytest.fixture(scope="module")
def assemblies(tmp_path_factory):
    from gearcad.core.analysis import analyze
    from gearcad.solids import export as E
    from gearcad.solids.build import build_all, make_parts

    design = corner_designs()[7]                 # 17-30: few teeth, quick to read back
    a = analyze(design)
    built = make_parts(design, a, None)
    out = tmp_path_factory.mktemp("asm") / design.name
    build_all(design, a, out, formats=("step",), progress=None, built=built)
    translator = out.parent / "translator.step"
    E.export_step(E.assembly(built[1]), translator)
    return out, translator, built[1]


def _tree(path) -> list:
    """(depth, name, volume, colour) of every label of the file as OCCT's XCAF reader sees
    it, references resolved to what they refer to."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Quantity import Quantity_Color
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_Label
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType, XCAFDoc_DocumentTool
    try:
        from OCP.TDF import TDF_LabelSequence
    except ImportError:                          # OCP 8
        from OCP.collections import Sequence_TDF_Label as TDF_LabelSequence

    doc = TDocStd_Document(TCollection_ExtendedString("doc"))
    reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    reader.SetNameMode(True)
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    assert reader.Transfer(doc)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    out = []

    def name(label):
        n = TDataStd_Name()
        return n.Get().ToExtString() if label.FindAttribute(TDataStd_Name.GetID_s(), n) else ""

    def colour(label):
        c = Quantity_Color()
        for kind in (XCAFDoc_ColorType.XCAFDoc_ColorSurf, XCAFDoc_ColorType.XCAFDoc_ColorGen):
            if XCAFDoc_ColorTool.GetColor_s(label, kind, c):
                return tuple(round(v, 4) for v in (c.Red(), c.Green(), c.Blue()))
        return None

    def walk(label, depth):
        ref = TDF_Label()
        if shapes.IsReference_s(label) and shapes.GetReferredShape_s(label, ref):
            label = ref
        g = GProp_GProps()
        BRepGProp.VolumeProperties_s(shapes.GetShape_s(label), g)
        out.append((depth, name(label), g.Mass(), colour(label)))
        if shapes.IsAssembly_s(label):
            kids = TDF_LabelSequence()
            shapes.GetComponents_s(label, kids)
            for i in range(1, kids.Length() + 1):
                walk(kids.Value(i), depth + 1)

    free = TDF_LabelSequence()
    shapes.GetFreeShapes(free)
    for i in range(1, free.Length() + 1):
        walk(free.Value(i), 0)
    return out


def test_composed_assembly_reads_back_as_the_translators(assemblies):
    out, translator, parts = assemblies
    composed, written = _tree(out / "assembly.step"), _tree(translator)
    assert [t[:2] for t in composed] == [t[:2] for t in written]
    assert [t[1] for t in composed] == ["harmonic_drive", "flexspline", "circular_spline",
                                        "wave_generator", "wave_generator_cam",
                                        "wave_generator_bearing"]
    for c, w in zip(composed, written):
        assert c[2] == pytest.approx(w[2], rel=1e-9), c[1]
        if c[0] and not c[1] == "wave_generator":      # every solid keeps its colour
            assert c[3] is not None and c[3] == w[3], c[1]
    assert composed[1][2] == pytest.approx(parts["flexspline"].volume_brep, rel=1e-9)


def test_every_entity_is_defined_once_and_every_reference_resolves(assemblies):
    out, _, _ = assemblies
    data = (out / "assembly.step").read_bytes().split(b"\nDATA;\n", 1)[1]
    defined = [int(n) for n in re.findall(rb"(?m)^#(\d+)\s*=", data)]
    assert len(defined) == len(set(defined))
    used = {int(n) for n in re.findall(rb"#(\d+)", re.sub(rb"'(?:[^']|'')*'", b"''", data))}
    assert used <= set(defined)
    assert data.count(b"NEXT_ASSEMBLY_USAGE_OCCURRENCE(") == 5     # 3 parts, cam and ring
    assert data.count(b"APPLICATION_CONTEXT(") == 1


def test_gmsh_reads_the_composed_assembly(assemblies):
    gmsh = pytest.importorskip("gmsh")
    out, _, parts = assemblies
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.importShapes(str(out / "assembly.step"))
        gmsh.model.occ.synchronize()
        vols = sorted(gmsh.model.occ.getMass(*v) for v in gmsh.model.getEntities(3))
    finally:
        gmsh.finalize()
    wg = parts["wave_generator"]
    want = sorted([parts["flexspline"].volume_brep, parts["circular_spline"].volume_brep,
                   wg.cam.volume_brep, wg.bearing.volume_brep])
    assert vols == pytest.approx(want, rel=1e-6)


def test_a_file_in_another_layout_falls_back_to_the_translator(assemblies, tmp_path):
    from gearcad.solids.build import write_assembly_step
    from gearcad.solids.step_assembly import LayoutError, compose_assembly

    out, translator, parts = assemblies
    with pytest.raises(LayoutError):
        compose_assembly([("x.step", b"solid x\nendsolid x\n")], "x", "2000-01-01T00:00:00")
    # part files whose #1 is not the application protocol: the translator writes the assembly
    for n in ("flexspline", "circular_spline", "wave_generator"):
        (tmp_path / f"{n}.step").write_bytes(b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n"
                                              b"#1 = X();\nENDSEC;\nEND-ISO-10303-21;\n")
    write_assembly_step(parts, tmp_path)
    assert [t[1] for t in _tree(tmp_path / "assembly.step")] == [t[1] for t in _tree(translator)]


def test_entity_starts_read_on_the_bytes_are_the_line_by_line_ones():
    """Where each entity begins, read on the bytes at once, is where the entity pattern finds
    them, for numbers 1..N of every width; and a file whose entities are not numbered 1..N in
    order, or written as '#N = ...', or with a line that starts with '#' and is not an entity,
    is left to the line-by-line reading (None), which judges it as before."""
    import numpy as np

    from gearcad.solids.step_assembly import _ENTITY, _starts

    rng = np.random.default_rng(4)
    for n in (1, 3, 9, 10, 11, 99, 100, 101, 1234):
        recs = [b"#%d=REC('',#%d,\n  (%d.));\n" % (i, max(1, i - 1), rng.integers(99))
                for i in range(1, n + 1)]
        body = b"".join(recs)
        assert _starts(body) == [m.start() for m in _ENTITY.finditer(body)]
        if n > 2:
            k = int(rng.integers(1, n - 1))
            bad = [body.replace(recs[k], b""),                        # a gap
                   body.replace(b"#%d=" % (k + 1), b"#%d=" % (k + 2), 1),   # a number twice
                   body.replace(b"#%d=" % (k + 1), b"#%d = " % (k + 1), 1),  # blanks
                   body.replace(recs[k], recs[k] + b"#note\n")]          # not an entity
            for b in bad:
                assert _starts(b) is None
