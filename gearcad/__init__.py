"""gearcad: harmonic drive (strain wave) gears with double-circular-arc teeth.

The Python API (see :mod:`gearcad.api`)::

    import gearcad

    design = gearcad.load_design("templates/hd20-i80-reference.toml")
    analysis = gearcad.analyze(design)        # the exact conjugate CS tooth
    result = gearcad.check(analysis)          # result.verdict, result.min_clearance
    parts = gearcad.build(analysis)           # build123d solids (gearcad[cad])

``import gearcad`` loads nothing heavy: each public name is imported on first use, the analysis
with numpy and scipy (and numba for the compiled contact test, where installed); CAD, mesh and
plotting libraries are imported by the calls that use them. Units: mm and rad.
"""

from __future__ import annotations

# the public names and the modules that hold them, imported on first use (``import gearcad``
# itself loads no numpy)
_LAZY = {
    "Analysis": "gearcad.api", "CheckResult": "gearcad.api", "PartModel": "gearcad.api",
    "Parts": "gearcad.api", "analyze": "gearcad.api", "build": "gearcad.api",
    "check": "gearcad.api", "load": "gearcad.api", "run": "gearcad.api",
    "design": "gearcad.api", "DesignResult": "gearcad.api",
    "Design": "gearcad.core.design", "ToothParams": "gearcad.core.design",
    "load_design": "gearcad.files.templates",
    "BuildError": "gearcad.core.errors", "DesignError": "gearcad.core.errors",
    "GearcadError": "gearcad.core.errors", "SolveError": "gearcad.core.errors",
}

__all__ = ["Analysis", "BuildError", "CheckResult", "Design", "DesignError", "DesignResult",
           "GearcadError", "PartModel", "Parts", "SolveError", "ToothParams", "analyze", "build",
           "check", "design", "load", "load_design", "run", "__version__"]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name == "__version__":
        from importlib.metadata import version

        return version("gearcad")
    raise AttributeError(f"module 'gearcad' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
