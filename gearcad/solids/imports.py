"""How a process loads the CAD kernel, and when it may use OCCT's thread pool.

**The thread pool after a fork.** A process forked from one that had OCCT loaded inherits its
thread pool without the threads (a fork copies only the calling thread): a parallel validity
check or mesher there waits for ever. An at-fork hook, registered when ``gearcad.solids`` is
imported, keeps every such child off the pool (:func:`pool_allowed`); a child forked before
the kernel was loaded (the solids worker of the main job) loads its own and keeps the pool.

**Start-up.**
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
import os
import sys
import types

_POOL = {"allowed": True}


def pool_allowed() -> bool:
    """Whether the kernel may use OCCT's thread pool in this process (module docstring)."""
    return _POOL["allowed"]


def _after_fork_in_child() -> None:
    if "OCP" in sys.modules:
        _POOL["allowed"] = False


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)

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
