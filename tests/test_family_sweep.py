"""Family sweeps: product, zip, ranges, naming and the size helper against hand-written
member lists; values without float noise; bad sweeps named in one line."""

from __future__ import annotations

import re

import pytest
import tomli_w

from gearcad.core.errors import DesignError
from gearcad.family.members import load_family
from gearcad.family.runner import member_toml
from gearcad.family.sweep import sweep_values


def _family(tmp_path, reference_path, body: str, name="f"):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'[family]\nname = "{name}"\nbase = "{reference_path.as_posix()}"\n' + body)
    return load_family(p)


def _templates(fam):
    return {m.name: {k: v for k, v in m.raw.items() if k != "name"} for m in fam.members}


def test_product_equals_hand_written_members(tmp_path, reference_path):
    swept = _family(tmp_path, reference_path, '[sweep]\nname = "k{kappa}-z{z_flexspline}"\n'
                    '"wave_generator.kappa" = [1.0, 1.1]\n'
                    'gear = { z_flexspline = [160, 200] }\n')
    hand = ""
    for k in (1.0, 1.1):
        for z in (160, 200):
            hand += (f'[[member]]\nname = "k{k:g}-z{z}"\nwave_generator = {{ kappa = {k} }}\n'
                     f'gear = {{ z_flexspline = {z} }}\n')
    written = _family(tmp_path, reference_path, hand, "g")
    assert [m.name for m in swept.members] == ["k1-z160", "k1-z200", "k1.1-z160", "k1.1-z200"]
    assert _templates(swept) == _templates(written)
    assert swept.swept_keys == ("wave_generator.kappa", "gear.z_flexspline")
    assert swept.members[3].swept == {"wave_generator.kappa": 1.1, "gear.z_flexspline": 200}


def test_zip_pairs_values_and_repeats_single_ones(tmp_path, reference_path):
    fam = _family(tmp_path, reference_path,
                  '[sweep]\ncombine = "zip"\nname = "m{index}-{model}"\n'
                  '"gear.z_flexspline" = [100, 160, 200]\n'
                  '"gear.z_circular_spline" = [102, 162, 202]\n'
                  '"wave_generator.model" = "ellipse"\n')
    assert [m.name for m in fam.members] == ["m1-ellipse", "m2-ellipse", "m3-ellipse"]
    assert [(m.design.z1, m.design.z2, m.design.model) for m in fam.members] == [
        (100, 102, "ellipse"), (160, 162, "ellipse"), (200, 202, "ellipse")]


def test_zip_of_unequal_lists_is_refused(tmp_path, reference_path):
    with pytest.raises(DesignError, match=r"zip needs lists of one length \(size has 3, "
                                          r"ratio has 2\)"):
        _family(tmp_path, reference_path,
                '[sweep]\ncombine = "zip"\nsize = [14, 17, 20]\nratio = [50, 80]\n')


def test_ranges_step_num_and_whole_numbers():
    assert sweep_values("wave_generator.kappa", {"start": 0.9, "stop": 1.2, "step": 0.1}) == \
        [0.9, 1.0, 1.1, 1.2]
    assert [repr(v) for v in sweep_values("tooth.ha", {"start": 0.15, "stop": 0.2, "num": 6})] \
        == ["0.15", "0.16", "0.17", "0.18", "0.19", "0.2"]
    assert sweep_values("gear.z_flexspline", {"start": 100, "stop": 200, "step": 50}) == \
        [100, 150, 200]
    assert sweep_values("gear.z_flexspline", {"start": 100, "stop": 190, "step": 50}) == \
        [100, 150]
    assert sweep_values("ratio", {"start": 50, "stop": 150, "num": 3}) == [50, 100, 150]
    assert sweep_values("wave_generator.kappa", 1.05) == [1.05]
    with pytest.raises(DesignError, match="exactly one of step or num"):
        sweep_values("tooth.ha", {"start": 0.1, "stop": 0.2})
    with pytest.raises(DesignError, match="sweep.tooth.ha.step"):
        sweep_values("tooth.ha", {"start": 0.1, "stop": 0.2, "step": -0.01})


def test_size_helper_against_the_hand_derived_member(tmp_path, reference_path):
    """size 14, ratio 100: d = 1.4 in = 35.56 mm, z1 = 200, z2 = 202, m = 0.1778 mm; the tooth
    follows the module from the base (m = 0.3175)."""
    swept = _family(tmp_path, reference_path,
                    '[sweep]\nname = "hd{size}-i{ratio}"\nsize = [14, 20]\nratio = 100\n')
    hand = _family(tmp_path, reference_path,
                   '[[member]]\nname = "hd14-i100"\n'
                   'gear = { module = 0.1778, z_flexspline = 200, z_circular_spline = 202 }\n'
                   '[[member]]\nname = "hd20-i100"\n'
                   'gear = { module = 0.254, z_flexspline = 200, z_circular_spline = 202 }\n',
                   "g")
    assert _templates(swept) == _templates(hand)
    d = swept.members[0].design
    assert d.module * d.z1 == pytest.approx(35.56, abs=1e-9)
    assert d.ratio == pytest.approx(100.0)
    assert d.tooth.rho_a == pytest.approx(0.6 * 0.1778 / 0.3175, abs=1e-6)
    assert all(m.nominal for m in swept.members) and "not vendor data" in swept.nominal_note
    assert "not vendor data" in member_toml(swept, swept.members[0])


def test_size_helper_in_a_member_table_and_three_lobes(tmp_path, reference_path):
    fam = _family(tmp_path, reference_path,
                  '[[member]]\nname = "hd25-i80"\nsize = 25\nratio = 80\n'
                  '[[member]]\nname = "hd20-i60-3"\nratio = 60\nwave_generator = { lobes = 3 }\n'
                  '[[member]]\nname = "odd"\nratio = 80.25\n')
    by = {m.name: m for m in fam.members}
    assert by["hd25-i80"].design.module == pytest.approx(63.5 / 160)
    d3 = by["hd20-i60-3"].design
    assert (d3.z1, d3.z2, d3.lobes) == (180, 183, 3)
    # base pitch diameter kept (the module is written to the nanometre: d within z1 * 0.5 nm)
    assert d3.module * d3.z1 == pytest.approx(50.8, abs=180 * 0.5e-6)
    assert by["odd"].design is None
    assert "ratio = 80.25: z1 = ratio * lobes = 160.5 must be a whole number" in by["odd"].error


def test_expanded_members_carry_no_float_noise(tmp_path, reference_path):
    fam = _family(tmp_path, reference_path,
                  '[sweep]\nname = "hd{size}-i{ratio}"\nsize = [14, 17, 20, 25, 32]\n'
                  'ratio = [50, 80, 100, 120, 160]\n')
    assert len(fam.members) == 25
    for m in fam.members:
        text = tomli_w.dumps(m.raw)
        noisy = re.findall(r"\d+\.\d{7,}", text)
        assert not noisy, (m.name, noisy)
    # the reference ratio 80 at size 20 is the base design itself
    ref = next(m for m in fam.members if m.name == "hd20-i80")
    base = load_family(reference_path.parent / "hd-i80-family.toml").members[1]
    # (the shipped family's base is the reference template, which adds its [modification])
    assert {k: v for k, v in ref.raw.items() if k != "name"} == \
        {k: v for k, v in base.raw.items() if k not in ("name", "modification")}


def test_bad_sweeps_are_named(tmp_path, reference_path):
    cases = {
        '"tooth.nope" = [1, 2]': "sweep.tooth.nope: not a template key",
        'name = "a{kappa}"\nsize = [14, 20]': r"unknown field \{kappa\}",
        'name = "same"\nsize = [14, 20]': "member 'same': the name is used twice",
        'combine = "cross"\nsize = 20': "sweep.combine = 'cross'",
        'size = { start = 14, stop = 20, stride = 2 }': "sweep.size.stride: unknown range key",
    }
    for body, msg in cases.items():
        with pytest.raises(DesignError, match=msg):
            _family(tmp_path, reference_path, "[sweep]\n" + body + "\n")
