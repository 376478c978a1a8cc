"""The unloaded gap of every FS tooth, both flanks, at each WG angle: what the load-sharing
solve of :mod:`gearcad.engineering.load` needs from the exact 2D engine (docs/theory.md
section 8).

The gap of a flank is its circumferential backlash (:meth:`ClearanceEngine.backlash`): the
rigid rotation of the placed tooth about the gear centre that closes it, times ``r_p1``;
negative where the flank interferes unloaded (a preload). Teeth whose normal clearance on both
flanks exceeds ``reach`` cannot be reached by the elastic twist and get an infinite gap, as do
flanks that no CS flank faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gearcad.checks.axial import nominal_section_engine
from gearcad.checks.clearance import Sweep, sweep, tooth_period


@dataclass(frozen=True)
class GapMap:
    """The unloaded sweep (its clearances, mm) and the circumferential gap of every flank at
    ``r_p1`` (mm; inf: out of reach), (teeth, angles) each."""

    sweep: Sweep
    gap_right: np.ndarray
    gap_left: np.ndarray

    @property
    def theta(self) -> np.ndarray:        # WG turns relative to the CS, rad
        return self.sweep.theta

    @property
    def teeth(self) -> np.ndarray:
        return self.sweep.teeth

    @property
    def phi(self) -> np.ndarray:          # undeformed positions reduced to the lobe
        return self.sweep.phi

    @property
    def clearance_right(self) -> np.ndarray:
        return self.sweep.right

    @property
    def clearance_left(self) -> np.ndarray:
        return self.sweep.left


def gap_map(analysis, angles: int = 24, reach: float = 0.03) -> GapMap:
    """Gaps of all teeth at ``angles`` WG turns over one lobe period, both flanks (the
    nominal section's tooth as modified where the design carries a modification)."""
    d = analysis.design
    # the nominal section's tooth as modified (the backlash allowance opens every gap)
    engine = nominal_section_engine(d, analysis.profile, analysis.cs)
    sw = sweep(engine, angles)
    teeth = sw.teeth
    # one tooth of each class that stands at the same place of the lobe pattern: the sweep
    # shares its clearances within the class, and so do the gaps
    _, rep, inv = np.unique(teeth % tooth_period(d), return_index=True, return_inverse=True)
    phi_c = sw.phi[rep]
    near = np.minimum(sw.right[rep], sw.left[rep]) < reach
    g_r = np.full(phi_c.shape, np.inf)
    g_l = np.full(phi_c.shape, np.inf)
    if near.any():
        b = engine.backlash(phi_c[near])
        g_r[near] = np.where(np.isfinite(b["backlash_right"]), b["backlash_right"], np.inf)
        g_l[near] = np.where(np.isfinite(b["backlash_left"]), b["backlash_left"], np.inf)
    inv = inv.ravel()
    return GapMap(sweep=sw, gap_right=g_r[inv], gap_left=g_l[inv])


def loaded_behaviour(analysis, torques=None, speeds=None, angles: int | None = None):
    """The loaded behaviour of ``analysis.design`` (:func:`gearcad.engineering.load.loaded`)
    from its gap map: ``torques`` output torques in N m (default fractions of the rated
    torque), ``speeds`` input speeds in rpm, ``angles`` WG angles of the load-sharing solve
    (default ``[load] wg_angles``). Bad torques or speeds are one-line errors."""
    from gearcad.engineering.load import check_speeds, check_torques, load_inputs, loaded
    from gearcad.solids.dims import part_dims

    dims = part_dims(analysis.design, analysis)
    inputs = load_inputs(analysis.design, dims)
    if torques is not None:
        check_torques(torques, inputs, "torques")
    if speeds is not None:
        check_speeds(speeds, "speeds")
    gaps = gap_map(analysis, angles or inputs.wg_angles)
    return loaded(analysis, gaps, dims, torques, speeds, inputs)
