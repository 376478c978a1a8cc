"""Golden figures: every figure the README's "The published design in numbers" table prints is
computed here and must read, at the precision printed, exactly as the README has it; and each
is held against the independent source its row names (a published value, the brute force, a
closed form, the independent conjugate points).

A figure that changes because the code changed fails here until the README says the new one:
the README cannot drift from the code.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from brute_force import cs_polygon, side_clearances
from gearcad.checks.clearance import sweep
from gearcad.checks.coning import coning_check, coning_factors

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_rows(marker: str = "golden") -> dict[str, tuple[str, str]]:
    """``{figure: (second cell, third cell)}`` of the README table between the ``marker``
    start and end comments."""
    text = README.read_text(encoding="utf-8")
    block = text.split(f"<!-- {marker}:start -->")[1].split(f"<!-- {marker}:end -->")[0]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and not set(cells[0]) <= set("-: ") and cells[0] not in ("figure",
                                                                                   "design",
                                                                                   "section",
                                                                                   "minimum clearance of the toleranced FS"):
            rows[cells[0]] = (cells[1], cells[2])
    return rows


def readme_table() -> dict[str, tuple[str, str]]:
    """``{figure: (value, truth)}`` of the reference design's table."""
    return readme_rows("golden")


@pytest.fixture(scope="module")
def figures(reference_design, exact_analysis, engine):
    """The figures as the code computes them, formatted as printed, with what they rest on."""
    d, a = reference_design, exact_analysis
    sw = sweep(engine, 181)
    both = sw.both
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    flank = "right" if sw.right[k] <= sw.left[k] else "left"
    worst = float(both[k])
    bl = engine.backlash(2 * math.pi * np.arange(10) / d.z1)
    sections = coning_check(d, a.profile, a.cs, coning_factors(d), angles=181,
                            nominal=(engine, sw))
    contact = (both < 1e-3).sum(axis=0)
    out = {
        "minimum clearance over the WG turn (181 angles)":
            (f"{worst * 1e3:.3f} µm", {"value": worst, "phi": float(sw.phi[k]), "flank": flank}),
        "where": (f"tooth {int(sw.teeth[k[0]])}, {flank} flank, phi = {float(sw.phi[k]):.3f} rad",
                  None),
        "idle-flank backlash at tooth 9": (f"{bl['backlash_left'][9] * 1e3:.1f} µm",
                                           float(bl["backlash_left"][9])),
        "working-flank backlash, teeth 0-9, largest": (
            f"{np.abs(bl['backlash_right']).max() * 1e3:.2f} µm",
            float(np.abs(bl["backlash_right"]).max())),
        "coning, front / middle / rear section": (
            " / ".join(f"{s['min_clearance'] * 1e3:.1f}" for s in sections) + " µm", sections),
        "teeth within 1 µm of contact": (f"{contact.min()} to {contact.max()} of {d.z1}", None),
        "CS tip circle": (f"R = {a.cs.tip_radius:.3f} mm", float(a.cs.tip_radius)),
    }
    return out


def test_every_readme_figure_reads_as_the_code_computes_it(figures):
    table = readme_table()
    assert set(table) == set(figures), set(table) ^ set(figures)
    for name, (printed, _) in figures.items():
        assert table[name][0] == printed, (name, table[name][0], printed)


def test_each_figure_names_its_source():
    for name, (_, truth) in readme_table().items():
        assert re.search(r"brute force|published|independent|closed form|count", truth), name


def test_minimum_clearance_is_the_brute_force_one(figures, reference_design, exact_analysis,
                                                  engine):
    """The brute force (tests/brute_force.py) at the worst position, to 2.5 nm."""
    w = figures["minimum clearance over the WG turn (181 angles)"][1]
    a = exact_analysis
    br = side_clearances(engine.kin, a.profile, a.cs, w["phi"], cs_poly=cs_polygon(a.cs))
    assert br[0 if w["flank"] == "right" else 1] == pytest.approx(w["value"], abs=2.5e-6)


def test_backlash_figures_match_the_published_study(figures):
    """The study: the working flank within about +-1 µm over the first ten teeth, the idle
    flank opening to about 0.034 mm at the tenth (docs/reference-design.md)."""
    assert figures["working-flank backlash, teeth 0-9, largest"][1] < 1e-3
    assert figures["idle-flank backlash at tooth 9"][1] == pytest.approx(0.034, abs=0.002)


def test_coning_front_section_is_the_brute_force_one(figures, reference_design, exact_analysis):
    """The front section (``w0`` scaled by its coning factor) at its worst position, by the
    brute force, to 2.5 nm."""
    import dataclasses

    from gearcad.checks.clearance import ClearanceEngine
    from gearcad.core.kinematics import make_kinematics

    front = figures["coning, front / middle / rear section"][1][0]
    d = dataclasses.replace(reference_design, w0=reference_design.w0 * front["factor"])
    a = exact_analysis
    kin = make_kinematics(d, "exact")
    eng = ClearanceEngine(a.profile, a.cs, kin)
    sw = sweep(eng, 181)
    k = np.unravel_index(int(np.argmin(sw.both)), sw.both.shape)
    assert float(sw.both[k]) == pytest.approx(front["min_clearance"], abs=1e-12)
    br = side_clearances(kin, a.profile, a.cs, float(sw.phi[k]), cs_poly=cs_polygon(a.cs))
    assert min(br) == pytest.approx(front["min_clearance"], abs=2.5e-6)


def test_cs_tip_circle_matches_the_published_study(figures):
    assert figures["CS tip circle"][1] == pytest.approx(25.56, abs=0.01)


# ---------------------------------------------------------------------------------------------
# the loaded-behaviour table (gearcad load on the reference)


def load_table() -> dict[str, str]:
    """``{figure: gearcad's value}`` of the loaded-behaviour table."""
    return {k: v[0] for k, v in readme_rows("golden-load").items()}


def test_the_loaded_table_reads_as_gearcad_load_computes_it(exact_analysis):
    import gearcad
    from gearcad.engineering.load import loaded_section

    s = loaded_section(gearcad.load(exact_analysis))
    k = s["torsional_stiffness_Nm_per_rad"]
    e = s["efficiency"]
    rated = s["rated_torque_Nm"]
    eff = e["table"][e["speeds_rpm"].index(1000.0)][e["torques_Nm"].index(rated)]
    st = s["fs_stress_MPa"]
    want = {
        f"K1 / K2 / K3, N m/rad (T1 = {k['T1_Nm']:.1f}, T2 = {k['T2_Nm']:.1f} N m)":
            " / ".join(f"{k[n] / 1e4:.1f}e4" for n in ("K1", "K2", "K3")),
        f"twist at {rated:g} N m; lost motion at +-4 %":
            f"{s['twist_at_rated_arcmin']:.1f} arcmin; {s['lost_motion_arcmin']:.2f} arcmin",
        "efficiency, 1000 rpm, rated torque": f"{eff * 100:.0f} %",
        "FS Goodman safety factor at rated":
            f"{st['safety_factor']:.1f} ({st['critical'].replace('_', ' ')})",
        "FS rim bending stress": f"{st['rim_bending']:.1f} MPa (closed form "
                                 f"{st['rim_bending_closed_form']:.1f} MPa)",
    }
    assert load_table() == want
    # the ring stress is the thin-ring closed form of the two-lobe cosine (1 %)
    assert st["rim_bending"] == pytest.approx(st["rim_bending_closed_form"], rel=0.01)


# the other catalogue anchors (family members)

ANCHOR_MEMBERS = {"hd20-i80-reference": None, "hd20-i50": "hd-i80-family.toml",
                  "hd14-i80": "hd-i80-family.toml", "hd32-i100": "family-ratio100-sizes.toml"}


def test_the_anchor_table_reads_as_gearcad_load_computes_it():
    """Each member's K1 / K2 / K3 as the README prints them (two digits), computed on the
    member of the shipped family template; the loaded section works on each (it failed on
    hd20-i50 while the efficiency table looked torques up by float equality)."""
    from pathlib import Path

    import gearcad
    from gearcad.engineering.load import loaded_section
    from gearcad.family.members import load_family

    root = Path(__file__).resolve().parents[1] / "templates"
    rows = readme_rows("golden-anchors")
    assert set(rows) == set(ANCHOR_MEMBERS)

    def sci(v):
        m, e = f"{v:.1e}".split("e")
        e = int(e)
        if e == 3:                          # the catalogue's own form: 0.47e4
            return f"{v / 1e4:.2f}e4"
        return f"{float(m):.1f}e{e}"

    for name, fam in ANCHOR_MEMBERS.items():
        if fam is None:
            design = gearcad.load_design(root / f"{name}.toml")
        else:
            design = {m.name: m for m in load_family(root / fam).members}[name].design
        assert "modification" in design.parts      # each carries the reference's modification
        # the core analysis: the nominal section the load model takes needs no axial law
        from gearcad.core.analysis import analyze

        s = loaded_section(gearcad.load(analyze(design)))
        k = s["torsional_stiffness_Nm_per_rad"]
        assert rows[name][0] == " / ".join(sci(k[n]) for n in ("K1", "K2", "K3")), name
        assert s["dominant_compliance"] == "diaphragm"
        if fam is None:                   # the sentence below the table
            assert f"{s['lost_motion_arcmin']:.2f}" == "0.78"


# the tooth modification of the reference template, before (published) and after


def test_the_modification_table_reads_as_the_2d_engine_computes_it(reference_design,
                                                                   exact_analysis):
    """Before: the published design's coning sections; after: the reference template (the
    published design with its [modification]) per section, the margin over 9 sections and
    the law, at the precision printed."""
    from pathlib import Path

    import gearcad
    from gearcad.checks.axial import axial_table
    from gearcad.checks.coning import coning_check, coning_factors

    rows = readme_rows("golden-modification")
    ref = gearcad.load_design(Path(__file__).resolve().parents[1] / "templates"
                              / "hd20-i80-reference.toml")
    a = gearcad.analyze(ref)
    mod = a.modification
    assert mod.resolved and mod.backlash_allowance == pytest.approx(2e-3)
    before = coning_check(reference_design, exact_analysis.profile, exact_analysis.cs,
                          coning_factors(reference_design), 181)
    after = axial_table(ref, a.cs, mod, levels=3, angles=181)
    for name, b, t in zip(("front", "middle", "rear"), before, after):
        key = next(k for k in rows if k.startswith(name))
        assert key == f"{name} (z = {t['z_mm']:.3g} mm, w0 x {t['w0_factor']:.4f})"
        assert rows[key] == (f"{b['min_clearance'] * 1e3:.3f} µm",
                             f"{t['min_clearance_um']:.3f} µm")
    margin = min(r["min_clearance_um"] for r in axial_table(ref, a.cs, mod, angles=181))
    assert rows["smallest over 9 sections (the margin)"][1] == f"{margin:.3f} µm"
    e = mod.law.end_values
    assert rows["law: radial shift at the front / rear end face"][1] == \
        f"{e['shift_front'] * 1e3:.1f} / {e['shift_rear'] * 1e3:.1f} µm"
    ang = mod.law.taper_angles_deg()
    assert rows["taper angle of the tip cone, front / rear half"][1] == \
        f"{ang['front']:.4f} / {ang['rear']:.4f} deg"


def test_the_monte_carlo_table_reads_as_the_sensitivity_study_computes_it():
    """The same 200 seeded draws measured without and with the reference's modification, at
    the precision printed; paired, the modification moves every draw by 2 to 3 um."""
    import dataclasses
    from pathlib import Path

    import gearcad
    from gearcad.checks.axial import nominal_min_clearance
    from gearcad.engineering.sensitivity import sensitivity

    ref = gearcad.load_design(Path(__file__).resolve().parents[1] / "templates"
                              / "hd20-i80-reference.toml")

    def measure(nominal, a):
        plain = dataclasses.replace(a.design, parts={k: v for k, v in a.design.parts.items()
                                                     if k != "modification"})
        return {"without": nominal_min_clearance(plain, a.profile, nominal.cs),
                "with": nominal_min_clearance(a.design, a.profile, nominal.cs)}

    s = sensitivity(ref, "exact", 401, monte_carlo=200, seed=1, measure=measure)
    rows = readme_rows("golden-mc")
    got = {}
    for key in ("without", "with"):
        v = np.array(s.monte_carlo[key]["values"]) * 1e3
        got[key] = (f"{v.mean():.2f} µm ({v.std(ddof=1):.2f} µm)", f"{100 * (v < 0).mean():.0f} %")
    assert rows["mean (std)"] == (got["without"][0], got["with"][0])
    assert rows["draws below zero"] == (got["without"][1], got["with"][1])
    d = np.array(s.monte_carlo["with"]["values"]) - np.array(s.monte_carlo["without"]["values"])
    # the allowance adds its 2 um to every draw, the 1 um tip relief up to 1 um more where the
    # tip corner governs
    assert np.all(d * 1e3 >= 2.0 - 1e-6) and np.all(d * 1e3 <= 3.0 + 1e-6)
