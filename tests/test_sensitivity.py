"""Sensitivity: the envelope of a circle family is the offset of its centre's path, so a
larger convex radius moves both CS flanks back by exactly the same amount."""

import subprocess
import sys

import pytest

from gearcad.core.design import g1_residuals
from gearcad.engineering.sensitivity import perturbed, sensitivity


def test_convex_radius_offsets_both_flanks(reference_design):
    s = sensitivity(reference_design, "exact", 401, tolerances={"rho_a": 0.004})
    d = s.derivatives["rho_a"]
    assert d["concave_exact_shift"] == pytest.approx(-1.0, abs=1e-4)
    assert d["convex_exact_shift"] == pytest.approx(-1.0, abs=1e-4)
    # the fitted arcs follow within the fit's own noise
    assert d["concave_shift_mean"] == pytest.approx(-1.0, abs=0.02)
    assert d["convex_shift_mean"] == pytest.approx(-1.0, abs=0.05)


def test_perturbed_tooth_stays_g1(reference_design):
    for key in ("rho_a", "la", "Xa", "hl", "delta_L"):
        d = perturbed(reference_design, **{key: 0.003})
        t0 = g1_residuals(reference_design.module, reference_design.tooth)
        t1 = g1_residuals(d.module, d.tooth)
        assert t1 == pytest.approx(t0, abs=1e-6), key  # the nominal rounding is kept


def test_cli_table_and_monte_carlo(reference_path, tmp_path):
    js = tmp_path / "s.json"
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "sensitivity", str(reference_path),
                        "--samples", "161", "--monte-carlo", "4", "--json", str(js), "--plot",
                        str(tmp_path / "s.png")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "rho_a" in r.stdout and "Monte Carlo" in r.stdout
    assert js.is_file() and (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
