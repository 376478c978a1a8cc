"""The assembly STEP file composed from the parts' own STEP files.

Writing the assembly through the STEP translator transfers every part's B-rep a second time;
for the reference design that is as much work as all three part files together. The parts'
files already hold every entity the assembly needs, so :func:`compose_assembly` writes the
assembly as a text: a root product whose shape representation places each part at the origin,
then each part file's data section with its entities renumbered (their own application
context replaced by the root's), then, per part, the assembly links the translator writes
(``NEXT_ASSEMBLY_USAGE_OCCURRENCE``, ``CONTEXT_DEPENDENT_SHAPE_REPRESENTATION`` with an
``ITEM_DEFINED_TRANSFORMATION``). Names, colours (each part's styled items) and any
sub-assembly of a part (the wave generator's cam and bearing ring) come with its file.

It reads only files in the layout the translator writes (``#1`` the application protocol,
``#2`` the application context, ``#3`` the part's shape definition, entities numbered without
gaps). Anything else raises :class:`LayoutError`, and the caller writes the assembly through
the translator instead. Readers see the same products, names, colours, placements and solids
(tested: OCCT's reader and gmsh).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from gearcad.files.outputs import atomic_path


class LayoutError(ValueError):
    """A part file is not in the layout this module composes from."""


_ENTITY = re.compile(rb"(?m)^#(\d+)\s*=\s*")


def _data(text: bytes) -> tuple[bytes, bytes]:
    """(header, data section body) of a STEP file."""
    head, sep, rest = text.partition(b"\nDATA;\n")
    body, sep2, _ = rest.partition(b"ENDSEC;\nEND-ISO-10303-21;")
    if not sep or not sep2 or not head.startswith(b"ISO-10303-21;"):
        raise LayoutError("not a STEP exchange file")
    return head, body


def _entity(body: bytes, n: int, starts: list[int]) -> bytes:
    """The text of entity ``#n``, from where it begins to where the next one does
    (``starts``: :func:`_part`)."""
    if 1 <= n <= len(starts):
        end = starts[n] if n < len(starts) else len(body)
        m = re.compile(rb"#%d\s*=\s*(.*?);\r?\n\Z" % n, re.S).match(body, starts[n - 1], end)
        if m is not None:
            return m.group(1)
    raise LayoutError(f"entity #{n} not found")


#: powers of ten, for the digit count of an entity number
_TENS = 10 ** np.arange(1, 19, dtype=np.int64)


def _starts(body: bytes) -> list[int] | None:
    """Where each entity begins (its ``#`` at the start of a line), when they are numbered
    ``1..N`` in order and each number is followed by ``=``, checked on the bytes at once;
    None otherwise (then the entities are read one by one)."""
    a = np.frombuffer(body, np.uint8)
    h = np.flatnonzero(a == ord("#"))
    h = h[(h == 0) | (a[np.maximum(h - 1, 0)] == ord("\n"))]
    if h.size == 0:
        return None
    num = np.arange(1, h.size + 1, dtype=np.int64)
    width = np.searchsorted(_TENS, num, side="right") + 1
    if int(h[-1] + width[-1] + 1) >= a.size:
        return None
    for j in range(int(width.max())):
        sel = width > j
        digit = num[sel] // 10 ** (width[sel] - 1 - j) % 10 + ord("0")
        if not np.array_equal(a[h[sel] + 1 + j], digit):
            return None
    if not np.all(a[h + 1 + width] == ord("=")):
        return None
    return h.tolist()


def _part(text: bytes) -> dict:
    """The entities of one part file and the numbers the assembly links refer to."""
    _, body = _data(text)
    starts = _starts(body)
    if starts is None:
        found = list(_ENTITY.finditer(body))
        ids = [int(m.group(1)) for m in found]
        if ids != list(range(1, len(ids) + 1)):
            raise LayoutError("entities not numbered 1..N")
        starts = [m.start() for m in found]
    if len(starts) < 3:
        raise LayoutError("entities not numbered 1..N")
    if not _entity(body, 1, starts).startswith(b"APPLICATION_PROTOCOL_DEFINITION(") \
            or not _entity(body, 2, starts).startswith(b"APPLICATION_CONTEXT("):
        raise LayoutError("#1, #2 are not the application protocol and context")
    m = re.fullmatch(rb"SHAPE_DEFINITION_REPRESENTATION\(#(\d+),#(\d+)\)",
                     _entity(body, 3, starts))
    if m is None:
        raise LayoutError("#3 is not the part's shape definition")
    pds, rep = int(m.group(1)), int(m.group(2))
    m = re.fullmatch(rb"PRODUCT_DEFINITION_SHAPE\('',\s*'',\s*#(\d+)\)",
                     _entity(body, pds, starts))
    if m is None:
        raise LayoutError("the part's product definition shape is not in the usual form")
    pd = int(m.group(1))
    m = re.match(rb"(?:ADVANCED_BREP_)?SHAPE_REPRESENTATION\('',\s*\(#(\d+)",
                 _entity(body, rep, starts))
    if m is None:
        raise LayoutError("the part's shape representation is not in the usual form")
    origin = int(m.group(1))
    if not _entity(body, origin, starts).startswith(b"AXIS2_PLACEMENT_3D("):
        raise LayoutError("the part's representation does not start with its placement")
    m = re.search(rb"(?m)^#\d+\s*=\s*PRODUCT\('((?:[^']|'')*)'", body)
    name = m.group(1) if m else b""
    return {"body": body[starts[2]:], "count": len(starts), "pd": pd,
            "rep": rep, "origin": origin, "name": name}


def _renumber(body: bytes, prefix: bytes) -> bytes:
    """Entity numbers ``#N`` -> ``#<prefix>N``, except #1 and #2 (the application protocol and
    context), which become the root's own. ``prefix`` is one digit and a zero: entity numbers
    never start with 0, so the new numbers of different parts (and the root's, all below 100)
    cannot meet. The text is a few megabytes, so this is a plain replacement; a ``#`` inside a
    quoted string (only the context's label 'Context #1') changes with it, which changes no
    meaning."""
    out = body.replace(b"#", b"#" + prefix)
    return re.sub(rb"#" + prefix + rb"([12])(?![0-9])", rb"#\1", out)


_ROOT_CONTEXT = (
    b"( GEOMETRIC_REPRESENTATION_CONTEXT(3) \nGLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#%(u)d)) "
    b"GLOBAL_UNIT_ASSIGNED_CONTEXT(\n(#%(l)d,#%(a)d,#%(s)d)) REPRESENTATION_CONTEXT('Context #1',"
    b"\n  '3D Context with UNIT and UNCERTAINTY') )")


def compose_assembly(parts: list[tuple[str, bytes]], name: str, timestamp: str) -> bytes:
    """The assembly file of ``parts`` ([(file name, STEP text)], each placed at the origin)
    under the product ``name``."""
    read = [_part(text) for _, text in parts]
    k = len(read)
    if not 1 <= k <= 8:
        raise LayoutError(f"{k} parts: the assembly holds 1 to 8")
    out = [b"ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('Open CASCADE Model'),'2;1');\n",
           b"FILE_NAME('%s','%s',('Author'),('Open CASCADE'),\n  "
           b"'Open CASCADE STEP processor','gearcad','Unknown');\n"
           % (name.encode(), timestamp.encode()),
           b"FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n"]
    e = []
    e.append(b"APPLICATION_PROTOCOL_DEFINITION('international standard',\n  "
             b"'automotive_design',2000,#2)")
    e.append(b"APPLICATION_CONTEXT(\n  'core data for automotive mechanical design processes')")
    e.append(b"SHAPE_DEFINITION_REPRESENTATION(#4,#10)")
    e.append(b"PRODUCT_DEFINITION_SHAPE('','',#5)")
    e.append(b"PRODUCT_DEFINITION('design','',#6,#9)")
    e.append(b"PRODUCT_DEFINITION_FORMATION('','',#7)")
    e.append(b"PRODUCT('%s','%s','',(#8))" % (name.encode(), name.encode()))
    e.append(b"PRODUCT_CONTEXT('',#2,'mechanical')")
    e.append(b"PRODUCT_DEFINITION_CONTEXT('part definition',#2,'design')")
    places = [11 + 4 * i for i in range(k + 1)]
    ctx = 11 + 4 * (k + 1)
    e.append(b"SHAPE_REPRESENTATION('',(%s),#%d)"
             % (b",".join(b"#%d" % p for p in places), ctx))
    for p in places:
        e += [b"AXIS2_PLACEMENT_3D('',#%d,#%d,#%d)" % (p + 1, p + 2, p + 3),
              b"CARTESIAN_POINT('',(0.,0.,0.))", b"DIRECTION('',(0.,0.,1.))",
              b"DIRECTION('',(1.,0.,-0.))"]
    e.append(_ROOT_CONTEXT % {b"u": ctx + 4, b"l": ctx + 1, b"a": ctx + 2, b"s": ctx + 3})
    e += [b"( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )",
          b"( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) )",
          b"( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() )",
          b"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#%d,\n  "
          b"'distance_accuracy_value','confusion accuracy')" % (ctx + 1),
          b"PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#7))"]
    out += [b"#%d = %s;\n" % (i + 1, t) for i, t in enumerate(e)]
    # each part's entities but its #1, #2, renumbered; then its link to the root
    for i, part in enumerate(read):
        prefix = b"%d0" % (i + 1)
        out.append(_renumber(part["body"], prefix))
        rep, pd, origin = (int(prefix + b"%d" % part[f]) for f in ("rep", "pd", "origin"))
        link = 901 + 5 * i                              # 901.. (parts: 10N.. to 80N..)
        links = [
            b"CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(#%d,#%d)" % (link + 1, link + 3),
            b"( REPRESENTATION_RELATIONSHIP('','',#%d,#10) \n"
            b"REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#%d) \n"
            b"SHAPE_REPRESENTATION_RELATIONSHIP() )" % (rep, link + 2),
            b"ITEM_DEFINED_TRANSFORMATION('','',#%d,#%d)" % (origin, places[i + 1]),
            b"PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',\n  #%d)" % (link + 4),
            b"NEXT_ASSEMBLY_USAGE_OCCURRENCE('%d','%s','',#5,#%d,$)"
            % (i + 1, part["name"], pd),
        ]
        out += [b"#%d = %s;\n" % (link + j, t) for j, t in enumerate(links)]
    out.append(b"ENDSEC;\nEND-ISO-10303-21;\n")
    return b"".join(out)


def write_assembly(files: list[Path], path, name: str,
                   timestamp: str = "2000-01-01T00:00:00") -> Path:
    """Compose the assembly of the part files ``files`` into ``path`` (atomically)."""
    text = compose_assembly([(f.name, Path(f).read_bytes()) for f in files], name, timestamp)
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(text)
    return Path(path)
