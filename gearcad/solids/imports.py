"""Loading the CAD kernel without what gearcad never calls.

At start-up build123d imports scikit-learn for one function, ``detect_primitives`` (primitive
shapes recovered from an STL mesh), which gearcad does not use. That import is about a fifth of
build123d's (0.4 s of 2 s on a 2-core machine; measure it with
``python -X importtime -c "import build123d"``), and every process that builds or exports
solids pays it. :func:`defer_unused_imports` makes the first ``import build123d`` of the process
see a stand-in for ``sklearn.cluster`` whose ``DBSCAN`` imports the real one when it is first
called, so ``detect_primitives`` still works. The stand-in is removed from ``sys.modules`` as
soon as build123d is loaded: later imports of scikit-learn get the real package. It changes
nothing when build123d is already loaded or when build123d no longer imports scikit-learn.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
import types

_DEFERRED = "sklearn.cluster"


def _dbscan(*args, **kwargs):
    """scikit-learn's DBSCAN, imported on first use."""
    from sklearn.cluster import DBSCAN

    return DBSCAN(*args, **kwargs)


class _Loader(importlib.abc.Loader):
    def __init__(self, real):
        self._real = real

    def create_module(self, spec):
        return self._real.create_module(spec)

    def exec_module(self, module):
        placed = _DEFERRED not in sys.modules and "sklearn" not in sys.modules
        if placed:
            stand_in = types.ModuleType(_DEFERRED, "stand-in while build123d loads")
            stand_in.DBSCAN = _dbscan
            sys.modules[_DEFERRED] = stand_in
        try:
            self._real.exec_module(module)
        finally:
            if placed and sys.modules.get(_DEFERRED) is stand_in:
                del sys.modules[_DEFERRED]


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "build123d":
            return None
        _remove()
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)
        return spec


_FINDER = _Finder()


def _remove():
    if _FINDER in sys.meta_path:
        sys.meta_path.remove(_FINDER)


def defer_unused_imports() -> None:
    """Have the process's first ``import build123d`` skip scikit-learn (module docstring)."""
    if "build123d" not in sys.modules and _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)
