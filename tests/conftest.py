"""Shared fixtures: the reference design and its analyses, computed once per session."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "templates" / "hd20-i80-published.toml"   # the design as published
DATA = Path(__file__).resolve().parent / "data"   # copied from shared/data

os.environ.setdefault("MPLBACKEND", "Agg")

# CadQuery and build123d 0.13 need different OCP builds, so the CadQuery interop tests run in
# an environment of their own (the README's test command, `.ci/run`); in that environment
# CadQuery is installed and the file is collected, in the main one it is not collected at all
collect_ignore = [] if importlib.util.find_spec("cadquery") else ["test_cadquery.py"]


@pytest.fixture(scope="session")
def reference_path() -> Path:
    return REFERENCE


@pytest.fixture(scope="session")
def reference_design():
    from gearcad.files.templates import load_design

    return load_design(REFERENCE)


@pytest.fixture(scope="session")
def exact_analysis(reference_design):
    from gearcad.core.analysis import analyze

    return analyze(reference_design, "exact", "envelope", 1001)


@pytest.fixture(scope="session")
def approximate_analysis(reference_design):
    from gearcad.core.analysis import analyze

    return analyze(reference_design, "approximate", "envelope", 1001)


@pytest.fixture(scope="session")
def engine(reference_design, exact_analysis):
    """The exact 2D clearance engine of the reference design (exact CS, exact motion)."""
    from gearcad.checks.clearance import ClearanceEngine
    from gearcad.core.kinematics import make_kinematics

    a = exact_analysis
    return ClearanceEngine(a.profile, a.cs, make_kinematics(reference_design, "exact"))


def load_reference_points(principle: str):
    """The independent conjugate points (shared/data, copied into tests/data)."""
    path = DATA / f"reference-conjugate-points-{principle}.csv"
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    return np.genfromtxt(lines, delimiter=",", names=True, dtype=None, encoding="utf-8")
