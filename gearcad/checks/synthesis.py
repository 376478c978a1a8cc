"""Tooth synthesis: a double-arc tooth that meshes, for a size, a ratio and a lobe count.

The member is made as the family's size helper makes it (pitch diameter ``size / 10`` inch,
``z1 = ratio * lobes``, ``z2 = z1 + lobes``, module ``d / z1``) from a base template whose
tooth lengths are scaled with the module. The search then moves the free parameters of the
tooth, in module units (:data:`PARAMETERS`: ``rho_a``, ``rho_f``, ``delta_L_deg``, ``hl``,
``la``, ``Xa``, ``ha``, ``h``, ``ds`` and the WG factor ``kappa``), within bounds that follow
the module (:data:`BOUNDS`); the concave centre (``lf``, ``Xf``) is derived so that the tooth
is exactly G1 (:func:`gearcad.core.design.derive_g1_offsets`).

The written template carries a ``[modification]`` (:func:`request_modification`): the base's,
with the backlash allowance raised to the requested ``margin`` (the FS tooth thinned, so that
the exact conjugate pair, which touches, meshes with that clearance), and ``axial = "auto"``
where the base has no axial law (the law that brings each end section of the face width to
the nominal section's clearance under the cup's coning, solved by the check).

One evaluation (:func:`evaluate`) is the conjugate analysis, the exact 2D sweep of the nominal
section with the modified tooth over ``angles`` WG angles, the backlash of the first teeth and
the Hertz contact pressure. Its constraints, each with a slack (>= 0: satisfied): the verdict
with ``margin`` (min clearance >= margin - tolerance, the tolerance of the check: the flank
deviation + 1 nm), the tooth
thickness at the tip and the root (:data:`TIP_MIN`, :data:`ROOT_MIN` modules), the FS rim
thickness (:data:`RIM_MIN` of the pitch diameter) and the fit deviation of the CS arcs
(``max_fit``). A candidate that is no valid tooth (DesignError, SolveError, a failed fit)
gets a penalty, never an exception.

The optimiser is scipy's differential evolution (docs/synthesis.md says why): seeded, the
population evaluated in parallel by a pool of processes (:class:`Evaluator`), rows kept in
the order of the population so that the history and the result do not depend on the number
of processes; it stops on the evaluation or the time budget with the best design so far.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from gearcad.checks.axial import SOLVE_TOL as AXIAL_SOLVE_TOL
from gearcad.core.design import design_from_dict, derive_g1_offsets
from gearcad.core.errors import DesignError, GearcadError

INCH = 25.4

#: the free parameters, in the order of the search vector; lengths in modules
PARAMETERS = ("rho_a", "rho_f", "delta_L_deg", "hl", "la", "Xa", "ha", "h", "ds", "kappa")
#: bounds of each parameter: lengths in modules, delta_L in degrees, kappa unitless
BOUNDS = {"rho_a": (1.4, 2.6), "rho_f": (1.5, 2.8), "delta_L_deg": (6.0, 16.0),
          "hl": (0.03, 0.3), "la": (1.0, 1.6), "Xa": (0.1, 0.5), "ha": (0.5, 0.7),
          "h": (1.35, 1.75), "ds": (1.1, 1.5), "kappa": (0.9, 1.15)}
LENGTHS = ("rho_a", "rho_f", "hl", "la", "Xa", "ha", "h", "ds")

#: least tooth thickness at the tip line and at the root line, in modules
TIP_MIN = 0.3
ROOT_MIN = 1.2
#: least FS rim thickness (root radius - bore radius), as a fraction of the pitch diameter
RIM_MIN = 0.01
#: largest fit deviation of the CS arcs from the exact conjugate points, mm (default)
MAX_FIT = 1.0e-3
#: clearance counted as contact in the load-sharing objective, mm
CONTACT_TOL = 1.0e-3
#: teeth from the major axis whose working-flank backlash the backlash objective averages
BACKLASH_TEETH = 10
#: the largest margin asked for, in modules: beyond it the teeth would not engage
MAX_MARGIN = 0.1
#: the WG deflection must stay below this fraction of the neutral radius (the design rule)
W0_LIMIT = 0.05

#: objectives: name -> (what it is, unit)
OBJECTIVES = {
    "load-sharing": "teeth within 1 um of contact over the WG turn (mean; maximised)",
    "backlash": "working-flank backlash of the first teeth from the major axis (mean, um; "
                "minimised)",
    "pressure": "peak Hertz contact pressure over the conjugate regions (MPa; minimised)",
}
#: the score of a candidate that is no valid tooth, and the base of a constraint violation
INVALID = 1.0e6
INFEASIBLE = 1.0e3
#: the score given to population members left unevaluated once the budget ran out
UNEVALUATED = 1.0e9

#: clearance the search keeps in hand in the nominal section, mm: the automatic axial law
#: brings each end section to within its solve tolerance (20 nm) of the nominal section's
#: clearance, and the check sweeps 181 WG angles where the search sweeps 61 (10 nm)
MESH_GUARD = AXIAL_SOLVE_TOL + 1.0e-5

#: reduced settings of the search (the written design is checked in full)
SEARCH_SAMPLES = 1001
SEARCH_ANGLES = 61


# ---------------------------------------------------------------------------------------------
# the request


@dataclass(frozen=True)
class Request:
    """What is asked for: the member template (the start), the objective and the limits."""

    name: str
    size: float
    ratio: float
    lobes: int
    template: dict                 # the start: the base scaled to the member's module
    objectives: tuple[str, ...]
    margin: float                  # mm
    max_fit: float = MAX_FIT       # mm
    samples: int = SEARCH_SAMPLES
    angles: int = SEARCH_ANGLES

    @property
    def module(self) -> float:
        return self.template["gear"]["module"]


def min_ratio(lobes: int, kappa: float = BOUNDS["kappa"][0]) -> float:
    """The least ratio ``lobes`` allow: the WG deflection ``w0 = kappa m lobes / 2`` must stay
    below :data:`W0_LIMIT` of the neutral radius (about ``m z1 / 2``, ``z1 = ratio lobes``),
    with the smallest ``kappa`` of the bounds and a tooth of about 3 modules below the pitch
    circle: ``ratio > kappa / W0_LIMIT + 3 / lobes``."""
    return kappa / W0_LIMIT + 3.0 / lobes


def make_request(base: dict, size: float, ratio: float, lobes: int = 2,
                 model: str | None = None, objectives=("load-sharing",), margin: float = 0.0,
                 name: str | None = None, max_fit: float = MAX_FIT, samples: int = SEARCH_SAMPLES,
                 angles: int = SEARCH_ANGLES) -> Request:
    """The request for ``size`` (pitch diameter ``size / 10`` inch) and ``ratio`` with
    ``lobes`` from the ``base`` template (a dict, as read from TOML). One-line DesignError for
    an impossible request: a ratio the lobes do not allow, a margin larger than the tooth, an
    unknown objective."""
    if not (isinstance(lobes, int) and lobes >= 2):
        raise DesignError(f"lobes = {lobes!r}: must be a whole number >= 2")
    if not (math.isfinite(size) and size > 0):
        raise DesignError(f"size = {size!r}: must be > 0")
    if not (math.isfinite(ratio) and ratio > 0):
        raise DesignError(f"ratio = {ratio!r}: must be > 0")
    z1 = ratio * lobes
    if abs(z1 - round(z1)) > 1e-9:
        raise DesignError(f"ratio = {ratio:g}: z1 = ratio * lobes = {z1:g} must be a whole number")
    lo = min_ratio(lobes)
    if ratio < lo:
        raise DesignError(f"ratio = {ratio:g}: below the least that {lobes} lobes allow, "
                          f"{lo:g} (the WG deflection must stay below {W0_LIMIT:.0%} of the "
                          f"neutral radius)")
    objectives = tuple(objectives)
    if not objectives:
        raise DesignError("objective: name at least one of " + ", ".join(OBJECTIVES))
    for o in objectives:
        if o not in OBJECTIVES:
            raise DesignError(f"objective = {o!r}: unknown (known: {', '.join(OBJECTIVES)})")
    if len(set(objectives)) != len(objectives) or len(objectives) > 2:
        raise DesignError("objective: one objective or two different ones")
    z1 = int(round(z1))
    module = size / 10.0 * INCH / z1
    if not (math.isfinite(margin) and margin >= 0):
        raise DesignError(f"margin = {margin * 1e3:g} um: must be >= 0")
    if margin >= MAX_MARGIN * module:
        raise DesignError(f"margin = {margin * 1e3:g} um: larger than the tooth allows "
                          f"(below {MAX_MARGIN:g} module = {MAX_MARGIN * module * 1e3:.4g} um)")
    raw = copy.deepcopy(base)
    gear = raw.setdefault("gear", {})
    m0 = gear.get("module")
    tooth = raw.setdefault("tooth", {})
    if m0:
        f = module / m0
        for k in (*LENGTHS, "lf", "Xf"):
            if k in tooth:
                tooth[k] = tooth[k] * f
    gear.update(module=module, z_flexspline=z1, z_circular_spline=z1 + lobes)
    wg = raw.setdefault("wave_generator", {})
    wg["lobes"] = lobes
    wg.pop("w0", None)
    if model is not None:
        wg["model"] = model
    wg.setdefault("kappa", 1.0)
    tooth["derive_offsets"] = True
    raw["modification"] = request_modification(raw.get("modification"), margin)
    raw["name"] = name or f"hd{size:g}-i{ratio:g}" + (f"-n{lobes}" if lobes != 2 else "")
    for k in PARAMETERS:
        if k not in (tooth if k != "kappa" else wg):
            raise DesignError(f"tooth.{k}: the base template must set it")
    req = Request(name=raw["name"], size=float(size), ratio=float(ratio), lobes=lobes,
                  template=raw, objectives=objectives, margin=float(margin),
                  max_fit=float(max_fit), samples=samples, angles=angles)
    design_from_dict(template_of(req, start_vector(req)))   # one-line error for a bad base
    return req


def request_modification(base: dict | None, margin: float) -> dict:
    """The ``[modification]`` the synthesised template carries (template units: um): the
    base's, its backlash allowance raised to ``margin`` (mm) where smaller, and the automatic
    axial law where the base sets none (``axial`` absent or ``"none"``)."""
    mod = dict(base or {})
    allowance = float(mod.get("backlash_allowance", 0.0))
    margin_um = _round(margin * 1e3, 6)
    if margin_um > allowance:
        mod["backlash_allowance"] = margin_um
    if mod.get("axial", "none") == "none":
        mod["axial"] = "auto"
    return mod


def base_size_ratio(base: dict) -> tuple[float, float, int]:
    """The size (pitch diameter in tenths of an inch), ratio and lobe count of a full
    template: ``gearcad design --from T.toml`` without ``--size``/``--ratio`` synthesises the
    tooth of T's own gear."""
    gear, wg = base.get("gear") or {}, base.get("wave_generator") or {}
    try:
        m, z1, z2 = float(gear["module"]), int(gear["z_flexspline"]), int(gear["z_circular_spline"])
    except (KeyError, TypeError, ValueError):
        raise DesignError("--from: the template must set gear.module, gear.z_flexspline and "
                          "gear.z_circular_spline (or give --size and --ratio)") from None
    lobes = int(wg.get("lobes", z2 - z1))
    if z2 - z1 != lobes or lobes < 2:
        raise DesignError(f"--from: z2 - z1 = {z2 - z1} must equal the WG lobes ({lobes}) and "
                          "be >= 2")
    return _round(m * z1 * 10.0 / INCH, 9), z1 / lobes, lobes


# ---------------------------------------------------------------------------------------------
# vector <-> template


def bounds_of(z1: int) -> dict:
    """:data:`BOUNDS` for a flexspline of ``z1`` teeth: the upper bound of ``ds`` is raised to
    ``RIM_MIN z1 - 1`` modules where that is more than 1.5, so that the rim rule stays within
    reach at high ratios (the rim under the teeth is about ``ds + 1.3`` modules, the rule asks
    ``RIM_MIN z1`` modules)."""
    out = dict(BOUNDS)
    lo, hi = out["ds"]
    out["ds"] = (lo, max(hi, round(RIM_MIN * z1 - 1.0, 6)))
    return out


def bounds_array(req: Request | None = None) -> np.ndarray:
    b = BOUNDS if req is None else bounds_of(req.template["gear"]["z_flexspline"])
    return np.array([b[k] for k in PARAMETERS], dtype=float)


def start_vector(req: Request) -> np.ndarray:
    """The start (the scaled base tooth) in search units, clipped into the bounds."""
    m = req.module
    t, wg = req.template["tooth"], req.template["wave_generator"]
    x = []
    for k in PARAMETERS:
        v = wg[k] if k == "kappa" else t[k]
        x.append(v / m if k in LENGTHS else v)
    b = bounds_array(req)
    return np.clip(np.array(x, dtype=float), b[:, 0], b[:, 1])


def _round(v: float, digits: int) -> float:
    return float(round(float(v), digits))


def template_of(req: Request, x) -> dict:
    """The full template of search vector ``x``: lengths to the nanometre, the concave centre
    derived (exactly G1) and written out."""
    m = req.module
    raw = copy.deepcopy(req.template)
    tooth, wg = raw["tooth"], raw["wave_generator"]
    for k, v in zip(PARAMETERS, np.asarray(x, dtype=float)):
        if k == "kappa":
            wg[k] = _round(v, 6)
        elif k == "delta_L_deg":
            tooth[k] = _round(v, 6)
        else:
            tooth[k] = _round(v * m, 6)
    from gearcad.core.design import ToothParams

    tp = ToothParams(ha=tooth["ha"], h=tooth["h"], ds=tooth["ds"], rho_a=tooth["rho_a"],
                     rho_f=tooth["rho_f"], la=tooth["la"], Xa=tooth["Xa"], lf=0.0, Xf=0.0,
                     delta_L=math.radians(tooth["delta_L_deg"]), hl=tooth["hl"])
    g1 = derive_g1_offsets(m, tp)
    tooth["lf"], tooth["Xf"] = _round(g1.lf, 9), _round(g1.Xf, 9)
    tooth["derive_offsets"] = True
    return raw


# ---------------------------------------------------------------------------------------------
# one evaluation


def thicknesses(design) -> tuple[float, float]:
    """Tooth thickness at the tip line and at the root line, mm."""
    t, m = design.tooth, design.module
    alpha_a = math.asin((t.ha + t.Xa) / t.rho_a)
    tip = 2 * (-t.la + t.rho_a * math.cos(alpha_a))
    t_d = math.asin(max(-1.0, min(1.0, (t.Xf + t.hf) / t.rho_f)))
    root = 2 * (math.pi * m / 2 + t.lf - t.rho_f * math.cos(t_d))
    return tip, root


def measure(design, analysis, angles: int) -> dict:
    """The objective terms and the raw constraint values of one analysed design."""
    from gearcad.checks.axial import nominal_section_engine
    from gearcad.checks.clearance import sweep
    from gearcad.checks.pipeline import penetration_tolerance
    from gearcad.core.modification import modification_of
    from gearcad.engineering.contact import contact_quantities
    from gearcad.solids.dims import part_dims

    engine = nominal_section_engine(design, analysis.profile, analysis.cs)
    both = sweep(engine, angles).both
    # teeth within 1 um of contact once the allowance is taken up (the thinning opens every
    # flank by it along the normal)
    allowance = modification_of(design).backlash_allowance \
        if "modification" in (design.parts or {}) else 0.0
    in_contact = (both <= allowance + CONTACT_TOL).sum(axis=0)
    teeth = np.arange(BACKLASH_TEETH)
    bl = engine.backlash(2 * math.pi * teeth / design.z1)
    pos = teeth > 0
    work = ("right" if np.nanmedian(bl["clearance_right"][pos])
            <= np.nanmedian(bl["clearance_left"][pos]) else "left")
    b = np.asarray(bl[f"backlash_{work}"], dtype=float)
    b = b[np.isfinite(b)]
    cq = contact_quantities(analysis)
    p0 = np.asarray(cq.p0, dtype=float)
    p0 = p0[np.isfinite(p0)]
    tip, root = thicknesses(design)
    return {"min_clearance": float(both.min()), "allowance": float(allowance),
            "tolerance": float(penetration_tolerance(analysis, allowed_penetration(design))[0]),
            "flank_deviation": float(analysis.flank_deviation),
            "teeth_in_contact": float(in_contact.mean()),
            "backlash": float(b.mean()) if b.size else math.inf,
            "backlash_flank": work,
            "peak_pressure": float(p0.max()) if p0.size else math.inf,
            "tip_thickness": tip, "root_thickness": root,
            "rim_thickness": float(part_dims(design, analysis).flexspline.rim_thickness)}


def allowed_penetration(design) -> float | None:
    """``[check] allowed_penetration`` of the design, mm (None: the check's default)."""
    um = (design.parts.get("check") or {}).get("allowed_penetration")
    return None if um is None else float(um) * 1e-3


def slacks(req: Request, design, v: dict) -> dict:
    """Each constraint's slack (>= 0: satisfied), mm."""
    m = design.module
    return {"mesh": v["min_clearance"] - (req.margin - v["tolerance"]) - MESH_GUARD,
            "tip_thickness": v["tip_thickness"] - TIP_MIN * m,
            "root_thickness": v["root_thickness"] - ROOT_MIN * m,
            "rim_thickness": v["rim_thickness"] - RIM_MIN * m * design.z1,
            "fit_deviation": req.max_fit - v["flank_deviation"]}


#: the search's claim for a candidate whose nominal section meets the margin but not the guard
UNDECIDED = "undecided"


def claimed_verdict(row: dict) -> str:
    """What the search claims for a candidate over the face width: "meshes" where its nominal
    section meets the margin with the guard in hand (:data:`MESH_GUARD`), "interferes" where
    it misses the margin less the tolerance, :data:`UNDECIDED` in between (the end sections
    may fall either side; the full check decides)."""
    slack = row.get("slack_mesh", -math.inf) if row.get("valid") else -math.inf
    if slack >= 0:
        return "meshes"
    return UNDECIDED if slack + MESH_GUARD >= 0 else "interferes"


#: a slack is compared in these units (mm): micrometres for clearances, modules for
#: thicknesses, so that a violation of each weighs alike
def _slack_scale(name: str, m: float) -> float:
    return 1e-3 if name in ("mesh", "fit_deviation") else 0.1 * m


def terms(req: Request, v: dict) -> dict:
    """The objective terms, each as the search minimises it (dimensionless, about 1)."""
    out = {}
    for o in req.objectives:
        if o == "load-sharing":
            out[o] = -v["teeth_in_contact"] / (req.ratio * req.lobes)
        elif o == "backlash":
            out[o] = v["backlash"] * 1e3 / 10.0
        else:
            out[o] = v["peak_pressure"] / 1000.0
    return out


def evaluate(req: Request, x, samples: int | None = None, angles: int | None = None) -> dict:
    """One candidate: a row of the history (parameters, objective terms, slacks, score). A
    candidate that is no valid tooth gets the score :data:`INVALID` and its error."""
    from gearcad.core.analysis import analyze

    t0 = time.perf_counter()
    row: dict = {k: float(v) for k, v in zip(PARAMETERS, np.asarray(x, dtype=float))}
    try:
        design = design_from_dict(template_of(req, x))
        a = analyze(design, "exact", "envelope", samples or req.samples)
        v = measure(design, a, angles or req.angles)
    except (GearcadError, ValueError, ZeroDivisionError, FloatingPointError,
            np.linalg.LinAlgError) as exc:
        row.update(valid=False, feasible=False, score=INVALID, objective=math.nan,
                   error=" ".join(str(exc).split())[:200], seconds=time.perf_counter() - t0)
        return row
    s = slacks(req, design, v)
    tv = terms(req, v)
    objective = float(sum(tv.values()))
    violation = sum(max(0.0, -sl) / _slack_scale(k, design.module) for k, sl in s.items())
    feasible = violation == 0.0 and math.isfinite(objective)
    score = objective if feasible else INFEASIBLE + 10.0 * violation + (
        objective if math.isfinite(objective) else INFEASIBLE)
    row.update(valid=True, feasible=feasible, score=float(score), objective=objective,
               **{f"term_{k}": val for k, val in tv.items()},
               **{f"slack_{k}": val for k, val in s.items()},
               **{k: val for k, val in v.items()}, error="",
               seconds=time.perf_counter() - t0)
    return row


# ---------------------------------------------------------------------------------------------
# the search

_REQUEST: Request | None = None


def _init_worker(req: Request) -> None:
    import signal

    global _REQUEST
    _REQUEST = req
    signal.signal(signal.SIGTERM, signal.SIG_DFL)   # not the parent's handler: just end
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the parent's to handle


def _evaluate_in_worker(x) -> dict:
    return evaluate(_REQUEST, x)


class BudgetSpent(Exception):
    """Raised inside the optimiser's map once the budget is spent (stops it at once)."""


class Evaluator:
    """The map the optimiser evaluates its population with: a pool of ``jobs`` processes,
    the rows kept in population order (the history does not depend on ``jobs``), the budget
    enforced per candidate."""

    def __init__(self, req: Request, jobs: int, max_evals: int, max_seconds: float,
                 progress: Callable[[dict], None] | None = None):
        self.req = req
        self.jobs = max(1, int(jobs))
        self.max_evals = int(max_evals)
        self.max_seconds = float(max_seconds)
        self.progress = progress
        self.history: list[dict] = []
        self.t0 = time.perf_counter()
        self.stopped: str = ""
        self.pool = None
        if self.jobs > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
            self.pool = ctx.Pool(self.jobs, initializer=_init_worker, initargs=(req,))

    def close(self, finished: bool = True) -> None:
        if self.pool is not None:
            if finished:
                self.pool.close()
            else:
                self.pool.terminate()
            self.pool.join()
            self.pool = None

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def spent(self) -> str:
        if len(self.history) >= self.max_evals:
            return f"the evaluation budget ({self.max_evals}) ran out"
        if self.elapsed >= self.max_seconds:
            return f"the time budget ({self.max_seconds:g} s) ran out"
        return ""

    def best(self) -> dict | None:
        return min(self.history, key=lambda r: (r["score"], r["eval"]), default=None)

    def _record(self, rows) -> None:
        for r in rows:
            r["eval"] = len(self.history) + 1
            r["elapsed_s"] = self.elapsed
            self.history.append(r)
            if self.progress is not None:
                self.progress({"done": len(self.history), "max_evals": self.max_evals,
                               "elapsed": self.elapsed, "max_seconds": self.max_seconds,
                               "best": self.best()})

    def __call__(self, func, population):
        xs = [np.asarray(x, dtype=float) for x in population]
        scores = []
        for start in range(0, len(xs), self.jobs * 2):
            if self.spent():
                break
            room = self.max_evals - len(self.history)
            chunk = xs[start:start + min(self.jobs * 2, room)]
            if self.pool is None:
                rows = [evaluate(self.req, x) for x in chunk]
            else:
                rows = self.pool.map(_evaluate_in_worker, chunk, chunksize=1)
            self._record(rows)
            scores += [r["score"] for r in rows]
        self.stopped = self.stopped or self.spent()
        return scores + [UNEVALUATED] * (len(xs) - len(scores))


@dataclass(frozen=True)
class SearchResult:
    request: Request
    history: tuple
    best: dict                       # the best row (lowest score)
    stopped: str                     # why the search stopped, in words
    budget_ran_out: bool
    seconds: float
    ranked: tuple = field(default=(), repr=False)   # rows, best first (feasible before not)


def search(req: Request, seed: int = 0, max_evals: int = 400, max_seconds: float = 150.0,
           jobs: int = 1, popsize: int = 4, progress: Callable[[dict], None] | None = None
           ) -> SearchResult:
    """Differential evolution over :data:`PARAMETERS` from the start (the scaled base tooth,
    the first member of the population), seeded by ``seed``; stops when ``max_evals``
    candidates are evaluated, after ``max_seconds`` or when the population has converged."""
    from scipy.optimize import differential_evolution

    if max_evals < 1:
        raise DesignError(f"budget-evals = {max_evals}: must be >= 1")
    b = bounds_array(req)
    ev = Evaluator(req, jobs, max_evals, max_seconds, progress)

    def callback(intermediate_result=None):
        return bool(ev.spent())

    try:
        res = differential_evolution(
            lambda x: evaluate(req, x)["score"], bounds=b, x0=start_vector(req), seed=seed,
            popsize=popsize, maxiter=100000, tol=1e-9, atol=0.0, mutation=(0.5, 1.0),
            recombination=0.7, polish=False, init="latinhypercube", updating="deferred",
            workers=ev, callback=callback)
        converged = bool(res.success) and not ev.spent()
    except BaseException:
        ev.close(finished=False)
        raise
    ev.close()
    stopped = ev.stopped or ev.spent() or ("the population converged" if converged
                                           else "the optimiser stopped")
    ranked = tuple(sorted(ev.history, key=lambda r: (r["score"], r["eval"])))
    return SearchResult(request=req, history=tuple(ev.history), best=ranked[0], stopped=stopped,
                        budget_ran_out="budget" in stopped, seconds=ev.elapsed, ranked=ranked)


def pareto_front(rows, names: tuple[str, str]) -> list[dict]:
    """The feasible rows that no other feasible row beats in both objective terms."""
    pts = [r for r in rows if r.get("feasible")]
    a, b = (f"term_{n}" for n in names)
    front = [r for r in pts if not any(
        (o[a] <= r[a] and o[b] <= r[b]) and (o[a] < r[a] or o[b] < r[b]) for o in pts)]
    return sorted(front, key=lambda r: r[a])
