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
                     "region2": int((a.contact & (r.branch == 2)).sum()),
                     "exact_convex_radius": _exact_mean_radius(a.cs)})
    return rows


def _exact_mean_radius(cs) -> float:
    """The exact flank's own mean radius of curvature (arc-length weighted mean curvature)
    between the tip circle and the start of the fitted convex arc, from the exact-spline
    flank (a separate fit of the conjugate points, within nanometres of them)."""
    sp = cs.spline
    u = np.linspace(0.0, 1.0, 4001)
    p, d1, d2 = sp.point(u), sp.point(u, 1), sp.point(u, 2)
    r = np.hypot(*p.T)
    m = (r <= np.hypot(*cs.p_convex_start)) & (r >= cs.tip_radius)
    ds = np.hypot(*d1.T)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / ds**3
    return float(1.0 / abs(np.sum(kappa[m] * ds[m]) / np.sum(ds[m])))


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


def test_the_convex_radius_follows_the_exact_flanks_curvature(sweep):
    """Each fitted convex radius is within 0.04 mm of the exact flank's own mean radius of
    curvature over the same stretch (a circle fitted by least squares weighs the stretch
    otherwise than a mean), and each step of it (the largest, 0.08 mm where region
    2 ends, included) is the exact flank's step to within 0.015 mm: the fit moves as the
    conjugate does, no more."""
    for row in sweep:
        assert abs(row["convex"].radius - row["exact_convex_radius"]) < 0.04, row["kappa"]
    for a, b in zip(sweep, sweep[1:]):
        fit = b["convex"].radius - a["convex"].radius
        exact = b["exact_convex_radius"] - a["exact_convex_radius"]
        assert abs(fit - exact) < 0.015, (b["kappa"], fit, exact)


@pytest.mark.parametrize("key", ["ha", "h", "rho_a", "rho_f", "la", "Xa"])
def test_each_tooth_parameter_moves_the_radii_smoothly(key):
    radii = []
    for f in (0.995, 1.0, 1.005):
        a = gearcad.analyze(design_from_dict(make_template(20, 80, 2, "cosine", 1.0, {key: f},
                                                           name="p")))
        radii.append((a.cs.concave.radius, a.cs.convex.radius))
    steps = np.abs(np.diff(np.array(radii), axis=0))
    assert steps.max() < 0.01, (key, radii)
