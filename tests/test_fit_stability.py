"""The fitted CS arcs move smoothly with the design: a kappa sweep and a step of each tooth
parameter. The radii are what a drawing carries; a fit that swings with a small design change
(a short, ill-conditioned arc) cannot be dimensioned."""

import numpy as np
import pytest

import gearcad
from gearcad.core.design import design_from_dict
from tests.designs import make_template

KAPPAS = np.round(np.arange(0.95, 1.05 + 1e-9, 0.005), 3)
STEP = 0.02        # mm: largest change of a fitted radius per 0.005 of kappa
REGION_END_STEP = 0.1   # mm: the steps in which region 2 shrinks to nothing (its points at least
#                         halve): the lower flank changes from the conjugate of one FS arc to
#                         that of the other


@pytest.fixture(scope="module")
def sweep(reference_design):
    rows = []
    for k in KAPPAS:
        a = gearcad.analyze(reference_design.replace(name="k", kappa=float(k)))
        r = a.roots
        rows.append({"kappa": float(k), "concave": a.cs.concave, "convex": a.cs.convex,
                     "deviation": a.cs.flank_deviation,
                     "region2": int((a.contact & (r.branch == 2)).sum())})
    return rows


def test_kappa_sweep_fits_are_conditioned_and_close(sweep):
    for row in sweep:
        assert row["convex"] is not None
        for fit in (row["concave"], row["convex"]):
            assert not fit.ill_conditioned and fit.cond < 2e3, row["kappa"]
            assert fit.arc_span > 0.15, row["kappa"]
        assert row["deviation"] < 1e-3, row["kappa"]


def test_kappa_sweep_radii_move_smoothly(sweep):
    for a, b in zip(sweep, sweep[1:]):
        assert abs(b["concave"].radius - a["concave"].radius) < STEP, b["kappa"]
        step = abs(b["convex"].radius - a["convex"].radius)
        region_ends = b["region2"] < a["region2"] / 2
        assert step < (REGION_END_STEP if region_ends else STEP), (b["kappa"], step)
    # region 2 does end inside the sweep (the one step allowed more)
    assert sweep[0]["region2"] > 0 and sweep[-1]["region2"] == 0


@pytest.mark.parametrize("key", ["ha", "h", "rho_a", "rho_f", "la", "Xa"])
def test_each_tooth_parameter_moves_the_radii_smoothly(key):
    radii = []
    for f in (0.995, 1.0, 1.005):
        a = gearcad.analyze(design_from_dict(make_template(20, 80, 2, "cosine", 1.0, {key: f},
                                                           name="p")))
        radii.append((a.cs.concave.radius, a.cs.convex.radius))
    steps = np.abs(np.diff(np.array(radii), axis=0))
    assert steps.max() < 0.01, (key, radii)
