"""Shared geometry records in the STEP files: the same shape read back, fewer records.

The files written with shared records are compared with the translator's own text of the same
solid, record by record (walking both from their roots, every record of the translator's text
corresponds to one of the shared file with the same text, references included; only geometric
records are merged) and as read back by OCCT, build123d and gmsh."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from gearcad.solids.step_compact import GEOMETRY, compact_step

ROOT = Path(__file__).resolve().parents[1]

_RECORD = re.compile(rb"(?ms)^#(\d+)\s*=\s*(.*?);\r?\n(?=#|ENDSEC)")
_TOKEN = re.compile(rb"'(?:[^']|'')*'|#(\d+)")


def _records(text: bytes) -> dict[int, bytes]:
    body = text.split(b"\nDATA;\n", 1)[1]
    return {int(m.group(1)): m.group(2) for m in _RECORD.finditer(body)}


def _skeleton(t: bytes) -> tuple[bytes, list[int]]:
    """A record's text with its references taken out (and its blanks, '-0.' as '0.'), and
    the references in order."""
    refs = []

    def take(m):
        if m.group(1) is None:
            return m.group(0)
        refs.append(int(m.group(1)))
        return b"#"

    t = re.sub(rb"(?<=[(,])-0\.(?=[,)])", b"0.", re.sub(rb"\s+", b"", t))
    t = _TOKEN.sub(take, t)
    # the translator counts its assembly links per process: the second file's start at 3
    return re.sub(rb"^NEXT_ASSEMBLY_USAGE_OCCURRENCE\('\d+'", b"NAUO(", t), refs


def _same_structure(shared: bytes, plain: bytes) -> None:
    """Walk both files from their records that nothing refers to, in parallel: every record
    of the plain file corresponds to one record of the shared file with the same text, whose
    references correspond in turn; two plain records may share one only if they are
    geometry, and every record of the shared file is reached."""
    a, b = _records(shared), _records(plain)
    sa = {i: _skeleton(t) for i, t in a.items()}
    sb = {i: _skeleton(t) for i, t in b.items()}
    used_a = {r for _, refs in sa.values() for r in refs}
    used_b = {r for _, refs in sb.values() for r in refs}
    roots_a = [i for i in sorted(a) if i not in used_a]
    roots_b = [i for i in sorted(b) if i not in used_b]
    assert len(roots_a) == len(roots_b)
    pair: dict[int, int] = {}
    stack = list(zip(roots_b, roots_a))
    while stack:
        j, i = stack.pop()
        if j in pair:
            assert pair[j] == i
            continue
        pair[j] = i
        (ta, ra), (tb, rb) = sa[i], sb[j]
        assert ta == tb and len(ra) == len(rb), (ta, tb)
        stack.extend(zip(rb, ra))
    assert set(pair) == set(b) and set(pair.values()) == set(a)
    merged = Counter(pair.values())
    assert all(a[i].startswith(GEOMETRY) for i, n in merged.items() if n > 1)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The reference's modified flexspline (the largest part file) and the published design's
    circular spline and wave generator, each written with shared records and as the
    translator writes it; with each part's volume as built."""
    from gearcad.api import analyze
    from gearcad.files.templates import load_design
    from gearcad.solids import parts as P
    from gearcad.solids.dims import part_dims
    from gearcad.solids.export import export_step
    from gearcad.solids.kernel import volume

    out = tmp_path_factory.mktemp("shared")
    ref = analyze(load_design(ROOT / "templates" / "hd20-i80-reference.toml"))
    pub = analyze(load_design(ROOT / "templates" / "hd20-i80-published.toml"))
    dims = part_dims(pub.design, pub)
    parts = {"flexspline": P.Flexspline(ref, part_dims(ref.design, ref).flexspline),
             **P.build_parts(pub, dims, names=("circular_spline", "wave_generator"))}
    files = {}
    for name, part in parts.items():
        files[name] = (export_step(part, out / f"{name}.step"),
                       export_step(part, out / f"{name}-plain.step", shared=False),
                       volume(part.wrapped))
    return files


@pytest.mark.parametrize("name", ["flexspline", "circular_spline", "wave_generator"])
def test_every_record_is_the_translators_with_its_geometry_shared(written, name):
    shared, plain, _ = written[name]
    a, b = shared.read_bytes(), plain.read_bytes()
    _same_structure(a, b)
    ra = _records(a)
    assert sorted(ra) == list(range(1, len(ra) + 1))            # numbered without gaps
    geometry = Counter(re.sub(rb"\s+", b"", t) for t in ra.values() if t.startswith(GEOMETRY))
    assert max(geometry.values()) == 1                           # each one written once
    kinds = Counter(t.split(b"(", 1)[0] for t in ra.values() if not t.startswith(GEOMETRY))
    kinds_plain = Counter(t.split(b"(", 1)[0] for t in _records(b).values()
                          if not t.startswith(GEOMETRY))
    assert kinds == kinds_plain                                  # topology untouched
    assert len(a) < 0.7 * len(b)


@pytest.mark.parametrize("name", ["flexspline", "circular_spline", "wave_generator"])
def test_readers_see_the_same_solids(written, name):
    from build123d import import_step
    from OCP.BRepCheck import BRepCheck_Analyzer

    from gearcad.solids.kernel import volume

    shared, plain, part = written[name]
    got = [import_step(str(p)) for p in (shared, plain)]
    for g in got:
        assert g.is_valid and BRepCheck_Analyzer(g.wrapped).IsValid()
    assert volume(got[0].wrapped) == volume(got[1].wrapped)
    assert volume(got[0].wrapped) == pytest.approx(part, rel=1e-6)
    assert len(got[0].faces()) == len(got[1].faces())
    assert len(got[0].edges()) == len(got[1].edges())


def test_gmsh_reads_the_shared_records(written):
    gmsh = pytest.importorskip("gmsh")
    shared, _, part = written["flexspline"]
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        tags = gmsh.model.occ.importShapes(str(shared))
        gmsh.model.occ.synchronize()
        vols = [gmsh.model.occ.getMass(d, t) for d, t in tags if d == 3]
    finally:
        gmsh.finalize()
    assert len(vols) == 1 and vols[0] == pytest.approx(part, rel=1e-6)


def test_the_modified_flexspline_file_is_below_3_mb(written):
    shared, plain, _ = written["flexspline"]
    assert shared.stat().st_size < 3.0e6 < plain.stat().st_size


def test_quoted_text_keeps_its_hashes():
    """A name with '#' in it stays as written; the records it names are renumbered."""
    text = (b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n"
            b"#1 = PRODUCT('part #3','#2',(#4));\n"
            b"#2 = DIRECTION('',(0.,0.,1.));\n"
            b"#3 = DIRECTION('',(0.,0.,1.));\n"
            b"#4 = AXIS2_PLACEMENT_3D('',#5,#2,#3);\n"
            b"#5 = CARTESIAN_POINT('',(0.,-0.,0.));\n"
            b"ENDSEC;\nEND-ISO-10303-21;\n")
    out = compact_step(text)
    rec = _records(out)
    assert rec[1] == b"PRODUCT('part #3','#2',(#3))"
    assert rec[3] == b"AXIS2_PLACEMENT_3D('',#4,#2,#2)"
    assert sorted(rec) == [1, 2, 3, 4]


def test_a_reference_to_no_record_is_refused():
    from gearcad.solids.step_assembly import LayoutError

    text = (b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1 = VECTOR('',#9,1.);\n"
            b"ENDSEC;\nEND-ISO-10303-21;\n")
    with pytest.raises(LayoutError, match="#9"):
        compact_step(text)


def _random_step(rng) -> bytes:
    """A STEP text of seeded records: points and directions with repeats (and -0.), placements,
    lines, circles and swept surfaces over them, topology referring to any of those, quoted
    names holding '#', records split over lines and written in any order."""
    vals = ["0.", "-0.", "1.", "2.5", "-3.E-02"]

    def num():
        return vals[rng.integers(len(vals))]

    recs: list[bytes] = [b"APPLICATION_PROTOCOL_DEFINITION('x',#2)", b"APPLICATION_CONTEXT('c')",
                         b"SHAPE_DEFINITION_REPRESENTATION(#4,#5)"]
    def add(t: str) -> int:
        """Append a record; its number (records are numbered from 1 in list order)."""
        recs.append(t.encode())
        return len(recs)

    def pick(ids):
        return ids[rng.integers(len(ids))]

    pts = [add(f"CARTESIAN_POINT('',({num()},{num()},{num()}))")
           for _ in range(rng.integers(5, 25))]
    dirs = [add(f"DIRECTION('',({num()},{num()},\n{num()}))") for _ in range(rng.integers(3, 12))]
    vecs = [add(f"VECTOR('',#{pick(dirs)},{num()})") for _ in range(rng.integers(1, 6))]
    axes = [add(f"AXIS2_PLACEMENT_3D('',#{pick(pts)},#{pick(dirs)},#{pick(dirs)})")
            for _ in range(rng.integers(2, 10))]
    curves = [add(f"LINE('',#{pick(pts)},#{pick(vecs)})") for _ in range(rng.integers(1, 6))]
    curves += [add(f"CIRCLE('',#{pick(axes)},{num()})") for _ in range(rng.integers(1, 6))]
    add(f"SURFACE_OF_LINEAR_EXTRUSION('',#{pick(curves)},#{pick(vecs)})")
    verts = [add(f"VERTEX_POINT('',#{pick(pts)})") for _ in range(rng.integers(2, 8))]
    for _ in range(rng.integers(2, 10)):
        add(f"EDGE_CURVE('',#{pick(verts)},#{pick(verts)},#{pick(curves)},.T.)")
    add(f"PRODUCT('part #{pick(pts)}','it''s #1','',(#{pick(axes)}))")
    # one set refers to every geometric record (the translator writes none unreferenced)
    add("GEOMETRIC_SET('',(" + ",".join(f"#{i}" for i in range(4, len(recs) + 1)) + "))")
    lines = [b"#%d=%s;\n" % (i + 1, t) for i, t in enumerate(recs)]
    lines = lines[:3] + [lines[3 + k] for k in rng.permutation(len(lines) - 3)]
    return (b"ISO-10303-21;\nHEADER;\nFILE_NAME('x');\nENDSEC;\nDATA;\n" + b"".join(lines)
            + b"ENDSEC;\nEND-ISO-10303-21;\n")


def test_seeded_files_keep_their_structure_with_their_geometry_shared():
    """Over seeded texts (repeats, -0., quoted '#', multi-line records, any record order),
    every record of the translator's text has its counterpart in the shared text, only
    geometry is merged, the merging is complete (no two geometric records left with one key)
    and compacting again merges nothing more."""
    rng = np.random.default_rng(31)
    for _ in range(60):
        plain = _random_step(rng)
        shared = compact_step(plain)
        _same_structure(shared, plain)
        keys = [_skeleton(t) for t in _records(shared).values() if t.startswith(GEOMETRY)]
        assert len(keys) == len({(k, tuple(r)) for k, r in keys})
        assert len(_records(compact_step(shared))) == len(_records(shared))
