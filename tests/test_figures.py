"""Every plot, for the reference design and a three-lobe design: titles that say what is shown,
axis labels with their units in brackets, micrometres written µm, the key value annotated."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from gearcad.checks import pipeline
from gearcad.checks import report as rep
from gearcad.checks.clearance import cs_window
from gearcad.checks.settings import resolve_settings
from gearcad.core.analysis import analyze
from gearcad.core.geometry2d import chain_points
from gearcad.pictures.conjugate import figure_analysis

UNIT = re.compile(r"\[([^\]]+)\]")
#: axis labels that name a count, an index or a list of parameters, not a quantity with a unit
COUNTS = ("FS tooth", "teeth with", "draws")


@pytest.fixture(scope="module", params=["reference", "three-lobe"])
def checked(request, reference_design, exact_analysis):
    if request.param == "reference":
        d, a = reference_design, exact_analysis
    else:
        d = replace(reference_design, lobes=3, z2=163, name="three-lobe")
        a = analyze(d, "exact", "envelope", 401)
    s = resolve_settings(d, "exact", False, 401, False, angles=19)
    ctx = pipeline.run_stages(pipeline.prepare(d, s, a, None))
    return ctx


def _texts(fig):
    out = [t.get_text() for t in fig.findobj(lambda o: hasattr(o, "get_text"))]
    return [t for t in out if t]


def check_axes(fig, min_axes: int = 1):
    """Each data axes: a title (its own or the figure's), an x and a y label, a unit in
    brackets unless the label names a count; no 'um' anywhere."""
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(axes) >= min_axes
    sup = fig._suptitle.get_text() if fig._suptitle else ""
    for ax in axes:
        assert ax.get_title() or sup, "axes without a title"
        for lab in (ax.get_xlabel(), ax.get_ylabel()):
            assert lab.strip(), "axis without a label"
            if not lab.startswith(COUNTS):
                assert UNIT.search(lab), f"no unit in brackets: {lab!r}"
    for t in _texts(fig):
        assert not re.search(r"\bum\b", t), f"'um' written for micrometres: {t!r}"


def test_clearance_map(checked):
    r = checked.results["sweep_2d"]
    sw = r.sweep
    fig = rep.figure_map(sw.theta, sw.teeth, sw.both, "Clearance by tooth and WG angle",
                         tolerance=r.tolerance, worst=r.worst_index)
    check_axes(fig)
    mesh = fig.axes[0].collections[0]
    norm = mesh.norm
    # diverging, centred on 0, and the deepest interference inside the range (not clipped)
    assert norm.vcenter == 0.0
    assert norm.vmin <= sw.both.min() * 1e3 < 0 < norm.vmax
    assert norm.vmax <= 10.0                        # sub-micrometre structure stays visible
    # the fit tolerance marked on the colour bar, the worst cell marked where the minimum is
    cbar = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"][0]
    assert any(np.isclose(ln.get_ydata()[0], -r.tolerance * 1e3) for ln in cbar.lines)
    i, j = np.unravel_index(np.argmin(sw.both), sw.both.shape)
    marks = [ln for ln in fig.axes[0].lines if ln.get_marker() == "o"]
    assert marks and np.isclose(marks[0].get_xdata()[0], np.degrees(sw.theta[j]))
    assert marks[0].get_ydata()[0] == sw.teeth[i]
    assert any(f"{sw.both.min() * 1e3:+.3f}" in t for t in _texts(fig))
    fig.clf()


def test_backlash(checked):
    bl = checked.results["backlash"]
    n = checked.settings.backlash_teeth
    fig = rep.figure_backlash(bl.lobe, "Backlash per tooth", table_teeth=n)
    check_axes(fig, 2)
    work, idle = fig.axes[0], fig.axes[1]
    rng = rep.backlash_ranges(bl.lobe)
    assert rng["working"] in work.get_ylabel() and "working" in work.get_ylabel()
    assert rng["idle"] in idle.get_ylabel() and "idle" in idle.get_ylabel()
    assert work.get_yscale() == "linear" and idle.get_yscale() == "linear"
    # teeth 0..N from the major axis, as the table lists them; no negative teeth plotted
    xs = np.concatenate([ln.get_xdata() for ax in (work, idle) for ln in ax.lines
                         if len(ln.get_xdata()) > 2])
    assert xs.min() == 0 and xs.max() <= checked.design.z1 // (2 * checked.design.lobes)
    assert [r["tooth"] for r in bl.table] == list(range(n))
    # the working flank is the one that closes: its backlash in mesh is the smaller one
    lo, hi = rng["working_range"]
    assert hi < rng["idle_range"][1]
    assert any(f"{lo * 1e3:+.3f}" in t and f"{hi * 1e3:+.3f}" in t for t in _texts(fig))
    fig.clf()


def test_contact_count_has_integer_ticks(checked):
    r = checked.results["sweep_2d"]
    fig = rep.figure_contact(r.sweep.theta, r.in_contact, "Teeth in contact", 1.0)
    check_axes(fig)
    ticks = fig.axes[0].get_yticks()
    assert np.allclose(ticks, np.round(ticks))
    fig.clf()


def test_trajectories_title_states_the_turn(checked):
    a, d = checked.analysis, checked.design
    traj = checked.results["trajectories"]
    title = rep.trajectory_title(d.name, traj, d.lobes)
    assert "quarter" not in title and f"{d.lobes}-lobe" in title
    span = np.degrees(traj["wg_turn"].max())
    assert f"0\u2013{span:.0f}\u00b0" in title
    fig = rep.figure_trajectories(traj, chain_points(cs_window(a.cs), 1e-3), a.roots.xy,
                                  a.contact, title)
    check_axes(fig)
    # the legend sits outside the axes: it covers no curve
    leg = fig.axes[0].get_legend()
    fig.canvas.draw()
    lb = leg.get_window_extent()
    ab = fig.axes[0].get_window_extent()
    assert lb.x0 >= ab.x1 - 1
    fig.clf()


def test_conjugate_plot(checked):
    fig = figure_analysis(checked.analysis)
    check_axes(fig, 3)
    texts = " ".join(_texts(fig))
    assert "CS root circle" in texts and "CS tip circle" in texts
    assert "S2:" in texts and "Branch" in texts
    fig.canvas.draw()
    # legends of the geometry and root panels are below their axes, covering nothing
    for ax in fig.axes[:2]:
        leg = ax.get_legend()
        assert leg.get_window_extent().y1 <= ax.get_window_extent().y0 + 1
    fig.clf()


def test_sensitivity_tornado_sorted_and_histogram(reference_design):
    from gearcad.checks.clearance import lobe_min_clearance
    from gearcad.engineering.sensitivity import sensitivity
    from gearcad.engineering.sensitivity_report import figure

    def measure(nom, a):
        return {"min_clearance": lobe_min_clearance(a.profile, nom.cs, a.design, 181)}

    tol = {"rho_a": 2e-3, "la": 2e-3, "ha": 2e-3, "hl": 2e-3}
    s = sensitivity(reference_design, samples=201, tolerances=tol, monte_carlo=16,
                    measure=measure)
    fig = figure(s)
    check_axes(fig, 4)
    for ax in fig.axes[:3]:
        labels = [t.get_text().split()[0] for t in ax.get_yticklabels()]
        key = {0: "min_clearance", 1: "concave_exact_shift", 2: "convex_exact_shift"}[
            fig.axes.index(ax)]
        size = [abs(s.effect[n][key]) for n in labels]
        assert size == sorted(size)                   # widest bar on top
    hist = fig.axes[3]
    assert sum(p.get_height() for p in hist.patches) == s.monte_carlo["min_clearance"]["n"]
    assert "draws" in hist.get_ylabel()
    texts = " ".join(_texts(fig))
    assert "toward interference" in texts and "toward clearance" in texts
    fig.clf()


def test_teeth_in_mesh_at_the_major_axis(checked):
    r = checked.results["sweep_2d"]
    c0 = r.sweep.both[:, 0]
    assert r.sweep.theta[0] == 0.0
    fig = rep.figure_mesh(checked.analysis, checked.kinematics, c0, "Teeth in mesh")
    check_axes(fig)
    texts = _texts(fig)
    for i in (-2, 0, 2):                  # each tooth labelled with its own clearance
        assert any(t.startswith(f"tooth {i}\n{c0[i % checked.design.z1] * 1e3:+.3f}")
                   for t in texts)
    # tooth 0 drawn straddling the major axis (x = 0), its tip inside the CS root circle
    tooth0 = fig.axes[0].lines[4].get_xydata()
    assert tooth0[:, 0].min() < 0 < tooth0[:, 0].max()
    assert np.hypot(*tooth0.T).max() < checked.analysis.cs.root_radius
    fig.clf()


def test_verdict_box_is_never_green_beside_an_interference():
    base = {"verdict": "meshes", "verdict_text": "The set meshes: 0.105 um deep.",
            "rule": "r", "min_clearance": -1e-4, "max_penetration": 1e-4,
            "penetration_tolerance": 1.2e-4}
    assert rep._verdict(base)[0] == "ok"
    assert "µm" in rep._verdict(base)[1] and " um" not in rep._verdict(base)[1]
    assert rep._verdict({**base, "coning_verdict": "interferes"})[0] == "warn"
    assert rep._verdict({**base, "mesh_3d": "the 3D check disagrees at 2 placements"})[0] == \
        "warn"
    assert rep._verdict({**base, "verdict": "interferes"})[0] == "bad"
    # an older report without a rule: the sentence is made from the numbers, with depth and
    # place
    old = {k: v for k, v in base.items() if k not in ("rule", "verdict_text")}
    old["worst"] = {"tooth": 23, "flank": "left", "theta": 1.3885}
    cls, text, rule = rep._verdict(old)
    assert "0.100 µm" in text and "tooth 23" in text and rule
