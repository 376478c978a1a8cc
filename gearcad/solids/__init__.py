"""Solid models of the gear set (build123d / OCP): the only package of gearcad that imports
the CAD kernel. Entry points: :func:`gearcad.solids.build.make_parts`,
:func:`gearcad.solids.build.build_all` and the part classes in :mod:`gearcad.solids.parts`."""

from gearcad.solids.imports import defer_unused_imports

defer_unused_imports()
