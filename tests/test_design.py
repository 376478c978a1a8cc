"""Template validation: every bad input ends in one line naming the key and the limit, exit 2,
no traceback and no output file."""

import subprocess
import sys
import tomllib

import pytest

from gearcad.core.design import design_from_dict
from gearcad.files.templates import load_design
from gearcad.core.errors import DesignError


@pytest.fixture(scope="module")
def raw(reference_path):
    return tomllib.loads(reference_path.read_text())


def edited(raw, section, key, value):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    target = d if section is None else d.setdefault(section, {})
    if value is DELETE:
        target.pop(key)
    else:
        target[key] = value
    return d


DELETE = object()

BAD = [
    # (section, key, value, words that must appear in the message)
    ("tooth", "colour", 3, ["tooth.colour", "unknown key"]),
    (None, "extra", 1, ["extra", "unknown key"]),
    ("tooth", "rho_a", DELETE, ["tooth.rho_a", "missing"]),
    ("tooth", "rho_a", "big", ["tooth.rho_a", "number"]),
    ("gear", "z_flexspline", 160.5, ["gear.z_flexspline", "integer"]),
    ("tooth", "rho_a", -0.6, ["tooth.rho_a", "> 0"]),
    ("tooth", "Xa", 0.45, ["tooth.Xa", "ha + Xa", "rho_a"]),
    ("tooth", "ha", -0.05, ["tooth.ha", "> 0"]),            # tip below the pitch line
    ("tooth", "h", 0.15, ["tooth.h", "tooth.ha"]),
    ("gear", "z_circular_spline", 163, ["z2 - z1 = 3", "wave_generator.lobes = 2"]),
    ("gear", "z_circular_spline", 158, ["gear.z_circular_spline", "must exceed"]),
    ("tooth", "lf", 0.33, ["tooth.lf", "common tangent", "g1_tolerance"]),
    ("tooth", "hl", 0.06, ["tooth.hl", "g1_tolerance"]),
    ("tooth", "delta_L_deg", 95.0, ["tooth.delta_L_deg", "(0.0, 90.0)"]),
    ("wave_generator", "model", "square", ["wave_generator.model", "'cosine'"]),
    ("wave_generator", "w0", 2.0, ["wave_generator.w0", "5 %"]),
    ("wave_generator", "lobes", 1, ["wave_generator.lobes", ">= 2"]),
]


@pytest.mark.parametrize("section,key,value,words", BAD)
def test_bad_input_is_named(raw, section, key, value, words):
    with pytest.raises(DesignError) as exc:
        design_from_dict(edited(raw, section, key, value))
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_ellipse_needs_two_lobes(raw):
    d = edited(raw, "wave_generator", "model", "ellipse")
    d["wave_generator"]["lobes"] = 4
    d["gear"]["z_circular_spline"] = 164
    with pytest.raises(DesignError, match="wave_generator.lobes = 4"):
        design_from_dict(d)


def test_derive_offsets_rescues_a_kinked_profile(raw):
    d = edited(raw, "tooth", "lf", 0.3300)
    with pytest.raises(DesignError):
        design_from_dict(d)
    design = design_from_dict(d, derive_offsets=True)
    rep = design.g1_report
    assert abs(rep["tangency_residual"]) < 1e-14 and abs(rep["bc_length_residual"]) < 1e-14
    assert rep["given_tangency_residual"] == pytest.approx(0.0086 * 0.97815, abs=1e-4)
    assert rep["delta_lf"] == pytest.approx(-0.0086, abs=2e-4)


def test_cli_bad_template_one_line_exit_2(reference_path, tmp_path):
    bad = tmp_path / "bad.toml"
    text = reference_path.read_text()
    assert "Xa = 0.1009" in text
    bad.write_text(text.replace("Xa = 0.1009", "Xa = 0.45"))
    out_json = tmp_path / "a.json"
    out_png = tmp_path / "a.png"
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "analyze", str(bad), "--json",
                        str(out_json), "--plot", str(out_png)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stdout == ""
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "tooth.Xa" in err[0] and "Traceback" not in r.stderr
    assert not out_json.exists() and not out_png.exists()
    assert list(tmp_path.iterdir()) == [bad]


def test_cli_missing_file_and_bad_toml(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "analyze", str(tmp_path / "no.toml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no such file" in r.stderr and "Traceback" not in r.stderr
    bad = tmp_path / "broken.toml"
    bad.write_text("name = \n")
    r = subprocess.run([sys.executable, "-m", "gearcad.cli", "analyze", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "not valid TOML" in r.stderr and len(r.stderr.splitlines()) == 1


def test_reference_loads(reference_path):
    d = load_design(reference_path)
    assert d.w0 == pytest.approx(0.3175) and d.r_m == pytest.approx(24.69)
    assert d.ratio == pytest.approx(80.0)
