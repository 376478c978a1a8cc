"""Shared geometry records in a STEP file.

OCCT's STEP writer gives every geometric item its own record: each vertex, circle centre and
placement has its own ``CARTESIAN_POINT``, each placement its own ``DIRECTION`` records, even
where a hundred of them are ``(0.,0.,1.)``. On a toothed part that is more than half of the
records. :func:`compact_step` writes each distinct geometric record once and lets every user
refer to it, as STEP allows (a record may be referred to by any number of others): points,
directions, vectors, placements, curves and surfaces whose text, after their own references are
made shared, is the same are one record. Topology (vertices, edges, loops, faces, shells) and
the product structure are left as they are. The records are renumbered ``#1..#N`` without
gaps, the ones referred to most first (shorter numbers; the protocol, context and shape
definition stay ``#1..#3``), and written as ``#N=...;`` (the spaces around ``=`` are optional in
the exchange format).

Only equal texts are merged, so the numbers and therefore the shape read back are exactly
the ones written (``-0.`` is read as ``0.``): the same volume, faces and validity in OCCT's
reader, build123d and gmsh (tested). The modified flexspline of the reference goes from
5.0 MB to 3.0 MB, every part file to about 0.6 of its size.
"""

from __future__ import annotations

import re

import numpy as np

from gearcad.solids.step_assembly import LayoutError, _data

_LABEL = re.compile(rb"(?:\A|;\r?\n)#(\d+)\s*=\s*")     # a record's start and number
_NUMBER = re.compile(rb"#(\d+)")                              # a reference
_REF = re.compile(rb"'(?:[^']|'')*'|#(\d+)")                # a quoted text, or a reference
_BLANK = re.compile(rb"\s+")
_MINUS_ZERO = re.compile(rb"(?<=[(,])-0\.(?=[,)])")

#: the records that are pure geometry (no topology, no names but the empty label), by level:
#: a record refers to geometric records of lower levels only
_LEVELS = ((b"CARTESIAN_POINT(", b"DIRECTION("),
           (b"VECTOR(", b"AXIS1_PLACEMENT(", b"AXIS2_PLACEMENT_3D("),
           (b"LINE(", b"CIRCLE(", b"ELLIPSE(", b"PLANE(", b"CYLINDRICAL_SURFACE(",
            b"CONICAL_SURFACE(", b"SPHERICAL_SURFACE(", b"TOROIDAL_SURFACE("),
           (b"SURFACE_OF_LINEAR_EXTRUSION(", b"SURFACE_OF_REVOLUTION("))
GEOMETRY = tuple(t for level in _LEVELS for t in level)
_LEVEL = {t: k for k, level in enumerate(_LEVELS) for t in level}


def compact_step(text: bytes) -> bytes:
    """``text`` (a STEP exchange file) with every geometric record written once (module
    docstring). Raises :class:`LayoutError` for a text that is not an exchange file."""
    head, body = _data(text)
    parts = _LABEL.split(body.rstrip())
    if len(parts) < 3 or parts[0].strip() or not parts[-1].endswith(b";"):
        raise LayoutError("the data section is not a list of records '#N=...;'")
    ids = list(map(int, parts[1::2]))
    texts = parts[2::2]
    texts[-1] = texts[-1][:-1]
    same: dict[int, int] = {}          # record -> the record it is merged into
    # a geometric record refers only to geometric records of a lower level (points and
    # directions; vectors and placements; curves and elementary surfaces; swept surfaces) or
    # to records that are not merged, so level by level every reference of a record is already
    # shared when its text is made a key; geometric records carry no text but the empty
    # label, so every '#' in them is a reference. Each level's texts are normalised in one
    # pass, joined; of equal keys the last record in the file is kept
    levels: list[list[int]] = [[] for _ in _LEVELS]
    for k, t in enumerate(texts):
        if t.startswith(GEOMETRY):
            levels[_LEVEL[t[:t.index(b"(") + 1]]].append(k)
    for ks in levels:
        if not ks:
            continue
        key = b"\0".join([texts[k] for k in ks])
        key = _BLANK.sub(b"", key)
        if b"-0." in key:
            key = _MINUS_ZERO.sub(b"0.", key)
        if same and b"#" in key:
            parts = _NUMBER.split(key)
            get = same.get
            parts[1::2] = [b"#%d" % get(i, i) for i in map(int, parts[1::2])]
            key = b"".join(parts)
        keys = key.split(b"\0")
        lid = [ids[k] for k in ks]
        last = dict(zip(keys, lid))         # of equal keys, the last record in the file
        same.update({i: j for i, j in zip(lid, map(last.__getitem__, keys)) if j != i})
    # the records referred to most get the shortest numbers (the first three stay first: a
    # part file starts with its protocol, context and shape definition); a reference to a
    # merged record counts for the one it is merged into
    top = max(ids) + 1
    refs = np.array(_NUMBER.findall(b"".join(texts)) or [b""])
    if refs.dtype.itemsize > 18:      # a '#' and a long number in a quoted text: no record
        refs = refs[np.char.str_len(refs) <= 18]
    refs = refs[np.char.str_len(refs) > 0].astype(np.int64)
    target = np.arange(top)
    if same:
        target[np.fromiter(same.keys(), np.int64, len(same))] = \
            np.fromiter(same.values(), np.int64, len(same))
    uses = np.bincount(target[refs[refs < top]], minlength=top)
    kept_k = [k for k, i in enumerate(ids) if i not in same]
    kept_ids = np.array([ids[k] for k in kept_k], np.int64)
    order = np.concatenate([np.arange(min(3, kept_ids.size)),
                            3 + np.argsort(-uses[kept_ids[3:]], kind="stable")])
    kept = [texts[kept_k[o]] for o in order.tolist()]
    number = {i: b"#%d" % k for k, i in enumerate(kept_ids[order].tolist(), 1)}
    for i, j in same.items():
        number[i] = number[j]
    if len(number) != len(ids):
        raise LayoutError("two records with one number")

    def renumbered(m) -> bytes:
        return m.group(0) if m.group(1) is None else number[int(m.group(1))]

    # every reference renumbered in one pass; a record with quoted text other than empty
    # labels (where a '#' may be text) is renumbered on its own first, its '#' then hidden
    for k, t in enumerate(kept):
        if b"'" in t and t.count(b"'") != 2 * t.count(b"''"):
            kept[k] = _REF.sub(renumbered, t).replace(b"#", b"\1")
    try:
        out = _NUMBER.sub(lambda m: number[int(m.group(1))], b"\0".join(kept))
    except KeyError as e:
        raise LayoutError(f"a reference to #{e.args[0]}, which the file does not define") \
            from None
    out = b"".join([b"#%d=%s;\n" % (k, t) for k, t in
                    enumerate(out.replace(b"\1", b"#").split(b"\0"), 1)])
    return head + b"\nDATA;\n" + out + b"ENDSEC;\nEND-ISO-10303-21;\n"
