"""``gearcad analyze`` end to end: summary, JSON contract and plot."""

import json
import subprocess
import sys

import numpy as np
import pytest


@pytest.fixture(scope="module")
def run_analyze(reference_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("analyze")
    js, png = out / "a.json", out / "a.png"
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "analyze", str(reference_path),
                        "--json", str(js), "--plot", str(png), "--samples", "401"],
                       capture_output=True, text=True)
    return r, js, png


def test_summary(run_analyze):
    r, _, _ = run_analyze
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for word in ("r_m = 24.69000", "w0 = 0.31750", "l1 = 0.17804", "l2 = 0.22811",
                 "l3 = 0.52921", "tangency residual", "neutral-length mismatch", "concave",
                 "convex", "envelope vs kinematic"):
        assert word in out, word


def test_json_contract(run_analyze):
    r, js, _ = run_analyze
    data = json.loads(js.read_text())
    assert data["name"] == "hd20-i80-published"
    assert data["principle"] == "exact" and data["theory"] == "envelope"
    d = data["derived"]
    assert d["r_m"] == pytest.approx(24.69) and d["w0"] == pytest.approx(0.3175)
    assert d["l1"] == pytest.approx(0.17804, abs=1e-5)
    pts = data["conjugate_points"]
    assert len(pts) == 2 * 401
    first = min((p for p in pts if p["branch"] == 1), key=lambda p: p["s"])
    assert first["segment"] == "convex" and first["contact"] is True
    assert first["phi1"] == pytest.approx(0.0496, abs=1e-4)
    assert first["x"] == pytest.approx(0.1137, abs=1e-4) and first["y"] == pytest.approx(25.9057,
                                                                                      abs=1e-4)
    assert {p["segment"] for p in pts} == {"convex", "tangent", "concave"}
    reg = data["regions"][0]
    for k in ("branch", "segment", "phi1_min", "phi1_max", "contact_phi1_min",
              "contact_phi1_max"):
        assert k in reg
    for part in ("concave", "convex"):
        arc = data["cs_flank"][part]
        assert len(arc["center"]) == 2
        for k in ("radius", "rms", "max_deviation"):
            assert np.isfinite(arc[k])
    assert data["cs_flank"]["concave"]["radius"] == pytest.approx(0.62, abs=0.01)
    assert data["theory_agreement_rad"] < 1e-9


def test_plot_is_a_png(run_analyze):
    _, _, png = run_analyze
    head = png.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(head[16:20], "big")
    assert width > 1000


def test_derive_offsets_switch(reference_path, tmp_path):
    js = tmp_path / "d.json"
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "analyze", str(reference_path),
                        "--derive-offsets", "--samples", "121", "--json", str(js)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "offsets derived" in r.stdout
    d = json.loads(js.read_text())["derived"]
    assert abs(d["tangency_residual"]) < 1e-14
    assert abs(d["g1_report"]["given_tangency_residual"]) > 1e-5


def test_outputs_are_readable_like_ordinary_files(run_analyze):
    import os
    import stat

    _, js, png = run_analyze
    mask = os.umask(0)
    os.umask(mask)
    for f in (js, png):
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~mask
