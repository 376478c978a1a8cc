"""gearcad: harmonic drive (strain wave) gears with double-circular-arc teeth.

The Python API (see :mod:`gearcad.api`)::

    import gearcad

    design = gearcad.load_design("templates/hd20-i80-reference.toml")
    analysis = gearcad.analyze(design)        # the exact conjugate CS tooth
    result = gearcad.check(analysis)          # result.verdict, result.min_clearance
    parts = gearcad.build(analysis)           # build123d solids (gearcad[cad])

``import gearcad`` loads numpy and scipy only; CAD, mesh and plotting libraries are imported by
the calls that use them. Units: mm and rad.
"""

from __future__ import annotations

from gearcad.api import (Analysis, CheckResult, PartModel, Parts, analyze, build, check,
                         load, run)
from gearcad.core.design import Design, ToothParams
from gearcad.files.templates import load_design
from gearcad.core.errors import BuildError, DesignError, GearcadError, SolveError

__all__ = ["Analysis", "BuildError", "CheckResult", "Design", "DesignError", "GearcadError",
           "PartModel", "Parts", "SolveError", "ToothParams", "analyze", "build", "check",
           "load", "load_design", "run", "__version__"]


def __getattr__(name):
    if name == "__version__":
        from importlib.metadata import version

        return version("gearcad")
    raise AttributeError(f"module 'gearcad' has no attribute {name!r}")
