"""The parts as CadQuery objects: ``cadquery.Workplane`` over the same OCCT shapes.

CadQuery is an optional extra (``pip install 'gearcad[cadquery]'``); both libraries wrap OCCT
through OCP, so a shape passes from one to the other without conversion.
"""

from __future__ import annotations


def to_workplanes(shapes: dict) -> dict:
    """{name: build123d shape} -> {name: cadquery.Workplane} sharing the same TopoDS shapes."""
    try:
        import cadquery as cq
    except ModuleNotFoundError:
        from gearcad.core.errors import GearcadError

        raise GearcadError("Parts.to_cadquery: needs CadQuery; install with "
                           "pip install 'gearcad[cadquery]'") from None
    out = {}
    for name, shape in shapes.items():
        wrapped = shape.wrapped
        out[name] = cq.Workplane("XY").add(cq.Shape.cast(wrapped))
    return out
