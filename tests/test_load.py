"""The loaded behaviour: load sharing, torsional stiffness, efficiency, FS stress."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearcad
from gearcad.core.deformation import make_model
from gearcad.core.errors import DesignError
from gearcad.engineering import load as L


@pytest.fixture(scope="module")
def ref_load(exact_analysis):
    return gearcad.load(exact_analysis, torques=[5.0, 34.0], speeds=[1000.0], angles=6)


def test_ring_stress_matches_the_closed_form_for_the_two_lobe_cosine(reference_design):
    d = reference_design
    E, nu, t = 206000.0, 0.3, 0.83
    got = L.rim_bending(make_model(d), t, E / (1 - nu**2))
    closed = 1.5 * E * t * d.w0 / (d.r_m**2 * (1 - nu**2))
    assert got["amplitude"] == pytest.approx(closed, rel=0.01)
    # the exact curve's mean stress is second order in w0 / r_m
    assert abs(got["mean"]) < 0.05 * closed


def test_ring_stress_three_lobes_and_ellipse(reference_design):
    d3 = reference_design.replace(lobes=3, z_circular_spline=163)
    got = L.rim_bending(make_model(d3), 0.8, 226000.0)
    assert got["amplitude"] == pytest.approx(L.closed_form_rim_stress(
        226000.0 * 0.91, 0.3, 0.8, d3.w0, d3.r_m, 3), rel=0.02)
    de = reference_design.replace(model="ellipse")
    ge = L.rim_bending(make_model(de), 0.8, 226000.0)
    assert ge["amplitude"] == pytest.approx(L.closed_form_rim_stress(
        226000.0 * 0.91, 0.3, 0.8, de.w0, de.r_m, 2), rel=0.03)


def test_load_sharing_two_teeth_by_hand():
    r, k1, k2, g = 25.0, 2.0e4, 3.0e4, 2e-3         # mm, N/mm, N/mm, mm
    inf = np.array([np.inf, np.inf])
    k = np.array([k1, k2])
    gaps = np.array([0.0, g])
    # below the second tooth's gap only the first carries: u = T / (r k1)
    T = 0.5 * r * k1 * g
    u, fr, _ = L.solve_mesh(T, gaps, k, inf, k, r)
    assert u == pytest.approx(T / (r * k1), rel=1e-10)
    assert fr[1] == 0.0
    # beyond it both: T / r = k1 u + k2 (u - g)
    T = 3.0 * r * k1 * g
    u, fr, _ = L.solve_mesh(T, gaps, k, inf, k, r)
    assert u == pytest.approx((T / r + k2 * g) / (k1 + k2), rel=1e-10)
    assert fr == pytest.approx([k1 * u, k2 * (u - g)], rel=1e-10)
    assert r * fr.sum() == pytest.approx(T, rel=1e-10)


def test_twist_slope_at_high_torque_is_the_series_compliance(ref_load):
    m = ref_load.model
    T = m.inputs.rated
    dT = 1e-4 * T
    a, b = m.twist(T), m.twist(T + dT)
    st = m.state(T)
    slope = ((b["mesh"] + b["wall"] + b["diaphragm"] + b["cs"])
             - (a["mesh"] + a["wall"] + a["diaphragm"] + a["cs"])) / dT
    loaded = m.k_r * ((m.g_r - (st.u + m.u0)[None, :]) < 0)     # flanks whose gaps closed
    s = m.series
    fs = m.dims.flexspline
    G = 206000.0 / 2.6
    rw = fs.r_bore + fs.wall_thickness / 2
    Lw = fs.length - fs.face_width / 2 - fs.diaphragm_thickness / 2
    assert s.K_wall == pytest.approx(G * 2 * math.pi * rw**3 * fs.wall_thickness / Lw)
    hand = 1 / (m.r_p1**2 * loaded.sum(axis=0)) + 1 / s.K_wall + 1 / s.K_diaphragm + 1 / s.K_cs
    assert slope == pytest.approx(hand, rel=1e-6)


def test_efficiency_is_one_without_friction_and_bearing_torque(exact_analysis):
    d = exact_analysis.design.replace(load={"friction_model": "constant", "friction": 0.0,
                                            "bearing_f0": 0.0, "bearing_f1": 0.0})
    a = gearcad.analyze(d, samples=401)
    r = gearcad.load(a, torques=[10.0, 34.0], speeds=[500.0, 3000.0], angles=4)
    assert [e["efficiency"] for e in r.efficiency] == pytest.approx([1.0] * 4, abs=1e-12)


def test_energy_balance_at_every_point(ref_load):
    for e in ref_load.efficiency:
        losses = e["mesh_loss_W"] + e["bearing_loss_W"] + e["no_load_loss_W"]
        assert e["input_power_W"] == pytest.approx(e["output_power_W"] + losses, rel=1e-12)
        assert 0 < e["efficiency"] < 1
        assert e["efficiency"] == pytest.approx(e["output_power_W"] / e["input_power_W"])


def test_stiffness_grows_with_wall_thickness_and_face_width(exact_analysis):
    d = exact_analysis.design

    def K3(**changes):
        a = gearcad.analyze(d.replace(**changes), samples=401)
        return gearcad.load(a, torques=[34.0], speeds=[1000.0], angles=4).K[2]

    base = K3(flexspline={"wall_thickness": 0.4})
    assert K3(flexspline={"wall_thickness": 0.48}) > base
    assert K3(flexspline={"wall_thickness": 0.4, "face_width": 6.0}) > base


@pytest.mark.parametrize("bad, words", [(-1.0, ">= 0"), (math.nan, "finite"),
                                        (500.0, "momentary")])
def test_bad_loads_are_one_line_errors(ref_load, bad, words):
    with pytest.raises(DesignError) as exc:
        L.check_torques([5.0, bad], ref_load.inputs)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_bad_load_keys_are_one_line_errors(reference_design):
    for changes, key in (({"load": {"friction": -0.1}}, "load.friction"),
                         ({"material": {"endurance_limit_MPa": 0.0}},
                          "material.endurance_limit_MPa")):
        with pytest.raises(DesignError, match=key.replace(".", r"\.")):
            reference_design.replace(**changes)


def test_cli_load_rejects_a_bad_torque_in_one_line(reference_path, capsys):
    from gearcad.cli import main

    assert main(["load", str(reference_path), "--samples", "201", "--torque", "5,-2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--torque" in err[0]


def test_reference_loaded_section(ref_load):
    sec = L.loaded_section(ref_load)
    k = sec["torsional_stiffness_Nm_per_rad"]
    assert 0 < k["K1"] <= k["K2"] * 1.001 and k["T1_Nm"] < k["T2_Nm"]
    assert sec["lost_motion_arcmin"] > 0
    assert sec["fs_stress_MPa"]["safety_factor"] >= 2.5          # the default design
    ls = sec["load_sharing"]
    assert 10 < ls["teeth_loaded_max"] < ref_load.model.design.z1 / 2
    assert all(row["p0_MPa"] > 0 and row["h_min_um"] > 0 for row in ls["per_angle"])
    # the loaded teeth together carry the torque
    st = ref_load.states[34.0]
    assert st.torque == pytest.approx(34e3)


@pytest.mark.parametrize("changes", [{"lobes": 3, "z_circular_spline": 163},
                                     {"model": "ellipse"}])
def test_three_lobes_and_ellipse(reference_design, changes):
    d = reference_design.replace(name="variant", **changes)
    a = gearcad.analyze(d, samples=401)
    r = gearcad.load(a, torques=[10.0], speeds=[1000.0], angles=4)
    assert all(np.isfinite(r.K)) and min(r.K) > 0
    s = r.stress
    assert s["safety_factor"] > 0
    assert (s["safety_factor"] < s["target"]) == any("below the target" in w
                                                     for w in r.warnings)


@pytest.mark.parametrize("changes", [{}, {"lobes": 3, "z_circular_spline": 163},
                                     {"model": "ellipse"}],
                         ids=["reference", "three-lobe", "ellipse"])
def test_the_main_job_reports_the_loaded_behaviour(reference_design, changes, tmp_path):
    """The main job's check report carries the loaded section (report.json keys, the
    figure, the key figures and the tables of the page), equal to ``gearcad.load`` of the
    same analysis; ``--skip-load`` leaves it out."""
    import json

    d = reference_design.replace(name="variant", **changes) if changes else reference_design
    out = tmp_path / d.name
    gearcad.run(d, out, samples=401, angles=13, run_3d=False, steps=("analyze", "check"),
                progress=None)
    rep = json.loads((out / "check" / "report.json").read_text())
    ld = rep["loaded"]
    ref = L.loaded_section(gearcad.load(gearcad.analyze(d, samples=401)))
    for key in ("K1", "K2", "K3", "T1_Nm", "T2_Nm"):
        assert ld["torsional_stiffness_Nm_per_rad"][key] == pytest.approx(
            ref["torsional_stiffness_Nm_per_rad"][key], rel=1e-9)
    assert ld["lost_motion_arcmin"] == pytest.approx(ref["lost_motion_arcmin"], rel=1e-9)
    assert np.allclose(ld["efficiency"]["table"], ref["efficiency"]["table"], rtol=1e-9)
    sf = ld["fs_stress_MPa"]["safety_factor"]
    assert sf == pytest.approx(ref["fs_stress_MPa"]["safety_factor"], rel=1e-9)
    assert (out / "check" / "loaded.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (out / "check" / "report.html").read_text(encoding="utf-8")
    assert "Loaded behaviour at the rated torque" in page
    k1 = ld["torsional_stiffness_Nm_per_rad"]["K1"]
    assert f"{k1:.3g} / " in page and f"{sf:.2f} (" in page


def test_skip_load_leaves_the_loaded_section_out(reference_path, tmp_path):
    import json

    from gearcad.cli import main

    assert main(["run", str(reference_path), "--out", str(tmp_path), "--skip-build", "--no-3d",
                 "--angles", "7", "--samples", "201", "--skip-load"]) in (0, 3)
    rep = json.loads((tmp_path / "hd20-i80-published" / "check" / "report.json").read_text())
    assert "loaded" not in rep and "tooth_data" in rep
    assert not (tmp_path / "hd20-i80-published" / "check" / "loaded.png").exists()


def _bisect_root(T, gr, kr, gl, kl, r):
    """The load-sharing root by bisection on the residual written out term by term."""
    def res(u):
        return r * (np.sum(kr * np.maximum(u - gr, 0.0))
                    - np.sum(kl * np.maximum(-u - gl, 0.0))) - T
    lo, hi = -1.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if res(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi), res


def test_load_sharing_root_is_the_bisection_root_over_seeded_meshes():
    """The exact piecewise-linear solve against bisection on the residual over seeded gap
    and stiffness sets (closed and open gaps, gaps that never close, both torque signs, roots
    at a corner); without load, the unloaded position where the dead band is flat."""
    rng = np.random.default_rng(8)
    r = 25.0
    checked = unloaded = 0
    for _ in range(600):
        n = int(rng.integers(1, 30))
        gr, gl = rng.uniform(-2e-3, 5e-3, n), rng.uniform(-2e-3, 5e-3, n)
        gr[rng.random(n) < 0.3] = np.inf
        gl[rng.random(n) < 0.3] = np.inf
        if not (np.isfinite(gr).any() and np.isfinite(gl).any()):
            continue
        kr, kl = rng.uniform(1e3, 5e4, n), rng.uniform(1e3, 5e4, n)
        u0 = L.dead_band_centre(gr, kr, gl, kl, r)
        for T in (float(rng.uniform(-5e4, 5e4)), 0.0):
            if rng.random() < 0.2 and np.isfinite(gr).any():     # a root on a corner
                g = gr[np.isfinite(gr)][0]
                T = r * (np.sum(kr * np.maximum(g - gr, 0)) - np.sum(kl * np.maximum(-g - gl, 0)))
            u, fr, fl = L.solve_mesh(T, gr, kr, gl, kl, r, u0)
            ref, res = _bisect_root(T, gr, kr, gl, kl, r)
            assert abs(res(u)) <= 1e-9 * max(abs(T), 1.0)
            assert r * (fr.sum() - fl.sum()) == pytest.approx(T, abs=1e-9 * max(abs(T), 1.0))
            if T != 0.0:
                assert u == pytest.approx(ref, abs=1e-13)
                checked += 1
            elif min(gr) > -min(gl):           # an open dead band: the unloaded position
                assert u == u0
                unloaded += 1
    assert checked > 300 and unloaded > 30


def test_load_sharing_without_a_flank_to_carry_is_refused():
    from gearcad.core.errors import SolveError

    inf = np.array([np.inf, np.inf])
    k = np.array([1e4, 1e4])
    with pytest.raises(SolveError, match="no tooth flank carries"):
        L.solve_mesh(100.0, inf, k, np.array([1e-3, 2e-3]), k, 25.0)
    with pytest.raises(SolveError, match="every gap open"):
        L.solve_mesh(100.0, inf, k, inf, k, 25.0)
