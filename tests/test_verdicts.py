"""Meshing verdicts that hold across the design domain: the 2D engine against an independent
brute force (tests/brute_force.py) on designs at the corners of the domain and seeded random
ones (tests/designs.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brute_force import cs_polygon, side_clearances
from designs import corner_designs, random_designs
from gearcad.checks.clearance import ClearanceEngine, sweep
from gearcad.core.analysis import analyze
from gearcad.core.kinematics import make_kinematics

CORNERS = corner_designs() + random_designs(4, seed=21)


#: the engine against the brute force at the worst position: 2.5 nm (measured: 1.8 nm at most
#: over these 16 designs; the brute force measures exact segment distances between outlines
#: sampled every 2 um)
AT_WORST = 2.5e-6
#: over the engagement zone, where either clearance is below 20 um: 0.1 um (measured: 75 nm at
#: most, where the rim between the teeth is nearest; the engine's rim is a circle through three
#: exact points of the offset neutral curve, docs/theory.md)
OVER_ZONE = 1e-4


def tolerance(c: float) -> float:
    """The zone tolerance, or 2 % where deeper than 5 um."""
    return max(OVER_ZONE, 0.02 * abs(c)) if c < -5e-3 else OVER_ZONE


@pytest.mark.parametrize("design", CORNERS, ids=[d.name for d in CORNERS])
def test_engine_matches_brute_force(design):
    """Minimum clearance within 2.5 nm at the same tooth position and side; within 0.1 um
    (2 % deeper than 5 um) over the engagement zone; and nowhere over the lobe does the brute
    force find a worse position."""
    a = analyze(design, "exact", "envelope", 301)
    kin = make_kinematics(design, "exact")
    eng = ClearanceEngine(a.profile, a.cs, kin)
    sw = sweep(eng, 31)
    both = sw.both
    k = np.unravel_index(int(np.argmin(both)), both.shape)
    phi_w, c_w = float(sw.phi[k]), float(both[k])
    side_w = 0 if sw.right[k] <= sw.left[k] else 1
    poly = cs_polygon(a.cs)
    br = side_clearances(kin, a.profile, a.cs, phi_w, cs_poly=poly)
    assert br[side_w] == pytest.approx(c_w, abs=AT_WORST), (phi_w, br, c_w)
    if abs(br[0] - br[1]) > 2 * tolerance(c_w):
        assert int(np.argmin(br)) == side_w
    # a scan of the engagement zone: the engine agrees where it matters, and the brute force
    # finds no position worse than the engine's worst
    half = math.pi / design.lobes
    phis = np.concatenate([np.linspace(-half * 0.6, half * 0.6, 17),
                           phi_w + np.linspace(-0.02, 0.02, 5)])
    right, left = eng.clearance(phis)
    for phi, er, el in zip(phis, right, left):
        b = side_clearances(kin, a.profile, a.cs, float(phi), cs_poly=poly)
        for e, bb in ((er, b[0]), (el, b[1])):
            if min(e, bb) < 0.02:
                assert e == pytest.approx(bb, abs=tolerance(min(e, bb))), (phi, e, bb)
        assert min(b) >= c_w - tolerance(c_w)


# ---------------------------------------------------------------------------------------------
# one verdict: exit status, verdict line, warnings


def test_exit_status_and_verdict_line(tmp_path, reference_path, capsys):
    """A coning section 3 % deeper interferes, and the face width is in the verdict: exit 3,
    the last line says how deep and where (the section included); each section has its line.
    With --no-coning the nominal section alone meshes (exit 0) and the sentence says so."""
    import json

    from gearcad.cli import main

    args = ["check", str(reference_path), "--out", str(tmp_path), "--no-3d", "--angles", "31",
            "--backlash-teeth", "2", "--samples", "301"]
    assert main(args + ["--coning", "1.03", "1.0", "1.0"]) == 3
    out = capsys.readouterr().out.strip().splitlines()
    last = out[-1]
    assert last.startswith("VERDICT: interferes.") and "um deep" in last and "tooth" in last
    assert "front section" in last and "whole face width" in last
    assert any(ln.startswith("  section front: 2D") for ln in out)
    rep = json.loads((tmp_path / "hd20-i80-published" / "check" / "report.json").read_text())
    s = rep["summary"]
    assert s["verdict"] == "interferes" and s["coning_verdict"] == "interferes"
    assert s["design_verdict"] == "meshes" and s["worst"]["section"] == "front"
    assert s["parts_check"] == "not run" and "rule" in s and isinstance(rep["warnings"], list)
    assert main(args + ["--no-coning"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("VERDICT: meshes.") and "nominal section only" in last


def test_coning_off_from_the_template(reference_design):
    from gearcad.checks.settings import resolve_settings

    assert resolve_settings(reference_design.replace(check={"coning": False})).coning is False
    assert resolve_settings(reference_design).coning is True
    assert resolve_settings(reference_design).sections == 3


def test_warnings_reach_the_report(reference_design):
    """A design with a large neutral-length mismatch (three lobes) carries the warning."""
    a = analyze(reference_design.replace(lobes=3, z_circular_spline=163), "exact", "envelope",
                301)
    assert any("neutral curve" in w for w in a.warnings)
    assert all(isinstance(w, str) for w in a.warnings)


def test_cs_outline_closed_when_the_convex_fit_cannot_join():
    """A three-lobe design with only 7 region-2 contact points: fitted alone, they give a
    circle (radius ~200 mm) that holds the concave circle: no crossing and no internal
    tangent. The concave arc then runs on to the tip circle, the outline stays closed, and the
    user is told. The whole lower flank (region 2 and the conjugate of the FS concave arc, as
    the analysis fits it) gives a convex arc that joins."""
    from gearcad.core.cs_flank import build_cs_flank
    from gearcad.core.geometry2d import chain_gaps

    d = random_designs(1, seed=2)[0]
    a = analyze(d, "exact", "envelope", 1001)
    assert a.cs.convex is not None and not any("neither crosses" in w for w in a.warnings)
    r, cs = a.roots, a.cs
    concave = a.contact & (r.branch == 1) & (r.segment == 0)
    region2 = a.contact & (r.branch == 2)
    assert 3 <= region2.sum() < 10
    alone = build_cs_flank(r.xy[concave], r.xy[region2], r.xy[a.contact], cs.root_radius,
                           cs.tip_radius, cs.fs_tip_path_radius, cs.fs_root_path_radius, d.z2,
                           d.max_arc_gap)
    assert alone.convex is None
    assert any("neither crosses" in w for w in alone.warnings)
    gap, _ = chain_gaps(alone.space_chain(), closed=False)
    assert gap < 1e-9
