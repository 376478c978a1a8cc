"""The Python API: design, analyse, build, check and run the main job from a script.

    import gearcad

    design = gearcad.load_design("templates/hd20-i80-reference.toml")
    variant = design.replace(name="hd20-i80-k11", kappa=1.1)
    analysis = gearcad.analyze(variant)                  # numpy and scipy only
    result = gearcad.check(analysis)                     # frozen CheckResult
    parts = gearcad.build(analysis)                      # build123d solids (needs gearcad[cad])
    parts.circular_spline.export_step("cs.step")

Every function returns frozen results; lengths are mm and angles radians. The CAD, mesh and
plotting libraries are imported only by the calls that need them. The command line is a thin
layer over these functions.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

from gearcad.core.analysis import ConjugateAnalysis
from gearcad.core.analysis import analyze as _analyze
from gearcad.core.design import Design
from gearcad.core.errors import DesignError, GearcadError, SolveError

#: the result of :func:`analyze`: roots, contact, conjugate regions and the fitted CS flank
Analysis = ConjugateAnalysis

Progress = Callable[[str], None] | None


def analyze(design: Design, principle: str = "exact", theory: str = "envelope",
            samples: int = 1001) -> Analysis:
    """The conjugate analysis of ``design``: the CS tooth as the envelope of the FS tooth
    family (``principle`` "exact" or "approximate"; ``theory`` "envelope" or "kinematic").
    A tooth modification with ``axial = "auto"`` gets its law here (the 2D engine per axial
    section, :mod:`gearcad.checks.axial`), so that the solids and the checks share it."""
    a = _analyze(design, principle, theory, samples)
    if "modification" in (design.parts or {}):
        from gearcad.checks.axial import with_resolved_modification

        a = with_resolved_modification(a)
    return a


# ---------------------------------------------------------------------------------------------
# solids


@dataclass(frozen=True)
class PartModel:
    """One solid (or the assembly) as a build123d object, with its measured volume."""

    name: str
    shape: Any                   # build123d Part or Compound
    volume: float                # mm^3, measured on the B-rep

    def export_step(self, path) -> Path:
        """STEP AP214 with names and colours, written atomically."""
        from gearcad.files.outputs import checked_output
        from gearcad.solids.export import export_step

        return export_step(self.shape, checked_output(path))

    def export_stl(self, path, tolerance: float | None = None) -> Path:
        """Binary STL, watertight, written atomically; ``tolerance`` is the chord error in mm
        (default 1e-3)."""
        from gearcad.files.outputs import checked_output
        from gearcad.solids.export import STL_BODY_TOLERANCE, export_stl

        tol = STL_BODY_TOLERANCE if tolerance is None else float(tolerance)
        shape = getattr(self.shape, "cam", None) or self.shape   # the WG: its cam (one manifold)
        return export_stl(shape, checked_output(path), None, tol, tol)


@dataclass(frozen=True)
class Parts:
    """The flexspline, circular spline and wave generator of one design, and their assembly."""

    design: Design
    analysis: Analysis
    dims: Any                    # gearcad.solids.dims.PartDims
    flexspline: PartModel
    circular_spline: PartModel
    wave_generator: PartModel
    assembly: PartModel
    outline_checks: dict = field(default_factory=dict)
    seconds: float = 0.0

    def volumes(self) -> dict[str, float]:
        return {p.name: p.volume for p in (self.flexspline, self.circular_spline,
                                            self.wave_generator)}

    def shapes(self) -> dict[str, Any]:
        return {p.name: p.shape for p in (self.flexspline, self.circular_spline,
                                           self.wave_generator)}

    def export(self, out_dir, formats=("step", "stl", "dxf"), stl_tolerance: float | None = None,
               progress: Progress = None) -> dict[str, Path]:
        """Everything ``gearcad build`` writes, into ``out_dir`` (complete or not at all)."""
        from gearcad.solids.build import build_all

        built = (self.dims, self.shapes(), self.outline_checks, self.seconds)
        return build_all(self.design, self.analysis, out_dir, formats, stl_tolerance,
                         progress=progress, built=built)

    def tooth_data(self, fs_ball: float | None = None, cs_ball: float | None = None) -> dict:
        """Tooth data and inspection dimensions of the FS and the CS (the contents of
        ``tooth_data.json``: module, teeth, pitch, tip and root diameters, arcs with their
        tolerance, tooth thickness, measurement over (FS) or between (CS) two balls);
        ``fs_ball`` / ``cs_ball``: a ball diameter in mm instead of the one chosen to touch
        the flanks at the pitch circle."""
        from gearcad.core.tooth_data import tooth_data

        return tooth_data(self.analysis, fs_ball, cs_ball)

    def drawing(self, part: str, out_dir, formats=("pdf", "svg", "dxf")) -> dict[str, Path]:
        """The A3 drawing of ``part`` ("flexspline" or "circular_spline") written into
        ``out_dir`` as ``<part>_drawing.pdf`` / ``.svg`` / ``.dxf``; {file name: Path}."""
        from gearcad.files.outputs import checked_output
        from gearcad.solids.drawing import write_drawing, write_drawing_dxf

        if part not in ("flexspline", "circular_spline"):
            raise ValueError(f"part {part!r}: a drawing is made of the flexspline or the "
                             f"circular_spline")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        data = self.tooth_data()
        files = write_drawing(self.analysis, self.dims, data, part, out,
                              tuple(f for f in formats if f in ("pdf", "svg")))
        if "dxf" in formats:
            path = checked_output(out / f"{part}_drawing.dxf")
            files[path.name] = write_drawing_dxf(self.analysis, self.dims, data, part, path)
        return files

    def assembled(self):
        """The assembly as it runs at WG angle 0: the FS rim deformed by the WG with every
        tooth placed by the exact kinematics, in mesh with the CS, around the cam and bearing
        (:class:`gearcad.solids.assembled.MeshingAssembly`; ``write_meshing`` exports it)."""
        from gearcad.solids.assembled import meshing_assembly

        return meshing_assembly(self.analysis, self.dims, self.shapes())

    def to_cadquery(self) -> dict[str, Any]:
        """The same OCCT shapes as ``cadquery.Workplane`` objects (needs ``gearcad[cadquery]``)."""
        from gearcad.solids.cadquery_interop import to_workplanes

        return to_workplanes(self.shapes())


def build(analysis: Analysis, progress: Progress = None) -> Parts:
    """The solids of ``analysis.design`` as build123d objects; every solid passes
    ``is_valid``. Raises DesignError (bad part dimensions) or BuildError (kernel failure)."""
    from gearcad.solids.build import make_parts, solid_volume
    from gearcad.solids.export import assembly

    dims, shapes, checks, seconds = make_parts(analysis.design, analysis, progress)
    models = {name: PartModel(name, shape, solid_volume(shape)) for name, shape in shapes.items()}
    asm = assembly(shapes)
    return Parts(design=analysis.design, analysis=analysis, dims=dims,
                 flexspline=models["flexspline"], circular_spline=models["circular_spline"],
                 wave_generator=models["wave_generator"],
                 assembly=PartModel("assembly", asm, sum(m.volume for m in models.values())),
                 outline_checks=checks, seconds=seconds)


# ---------------------------------------------------------------------------------------------
# checks


@dataclass(frozen=True)
class CheckResult:
    """The meshing verdict and the numbers behind it (lengths mm, angles rad)."""

    name: str
    verdict: str                 # "meshes" or "interferes"
    verdict_text: str
    min_clearance: float         # over the face width, as the verdict counts it (the 2D
    #                              engine and the mesh check of the built parts); negative:
    #                              penetration depth
    max_penetration: float
    tolerance: float             # allowed penetration: the CS flank as built from the exact
    #                              conjugate (+1 nm), or [check] allowed_penetration
    worst: dict                  # section, tooth, theta, phi, flank and source (2D engine or
    #                              mesh check) of the minimum clearance
    backlash: tuple              # per tooth from the major axis (dicts)
    teeth_in_contact: tuple[int, int]
    report: dict = field(repr=False, default_factory=dict)
    paths: dict = field(default_factory=dict)
    warnings: tuple = ()         # every warning of the design: analysis and contact (Hertz)

    @property
    def meshes(self) -> bool:
        return self.verdict == "meshes"

    @property
    def sections(self) -> tuple:
        """Per section of the face width (front to rear): the 2D engine's and the mesh check's
        smallest clearance, the one that counts and where (dicts, mm and rad)."""
        return tuple(self.report.get("summary", {}).get("face_width", ()))

    @property
    def exit_status(self) -> int:
        """What ``gearcad check`` exits with: 0 meshes, 3 interferes."""
        return 0 if self.meshes else 3

    def to_json(self) -> str:
        from gearcad.files.outputs import json_text

        return json_text(self.report)


def check(analysis: Analysis, out_dir=None, progress: Progress = None, *,
          run_3d: bool = True, parts: "Parts | None" = None, fs_step=None, cs_step=None,
          **settings) -> CheckResult:
    """Check the set over the whole face width: the FS teeth placed on the deformed neutral
    curve over the WG angles against the CS of ``analysis`` by the exact 2D engine (clearance
    map, backlash, trajectories, coning sections) and, with ``run_3d``, the mesh check of the
    built parts (:mod:`gearcad.checks.parts_check`): the solids of ``parts`` (from
    :func:`build`) where given, else built anew, or the STEP files ``fs_step`` and
    ``cs_step`` (checked first for being this design's parts: a one-line DesignError or
    BuildError otherwise). ``settings``: ``angles``, ``angles_3d``, ``tessellation``,
    ``sections``, ``contact_tol``, ``backlash_teeth``, ``coning``, ``cup_length``, as the
    ``[check]`` keys, ``allowed_penetration`` (um) included. With ``out_dir`` the report is
    written to ``out_dir/check/``."""
    from gearcad.checks import pipeline
    from gearcad.checks.settings import resolve_settings
    from gearcad.core.errors import DesignError

    s = resolve_settings(analysis.design, analysis.principle, run_3d, len(set(analysis.roots.s)),
                         settings.pop("coning", None), **settings)
    if (fs_step is not None or cs_step is not None) and not s.run_3d:
        raise DesignError("fs_step/cs_step: the given parts are checked by the mesh check, "
                          "which run_3d=False (or [check] parts_check = false) turns off")
    built = None if parts is None else {"flexspline": parts.flexspline.shape,
                                        "circular_spline": parts.circular_spline.shape}
    ctx, report = pipeline.evaluate(analysis.design, s, analysis, progress, built=built,
                                    fs_step=fs_step, cs_step=cs_step)
    if out_dir is not None:
        pipeline.write_report(ctx, report, out_dir)
    return check_result(report)


def check_result(report: dict) -> CheckResult:
    s = report["summary"]
    return CheckResult(name=report["name"], verdict=s["verdict"], verdict_text=s["verdict_text"],
                       min_clearance=s["min_clearance"], max_penetration=s["max_penetration"],
                       tolerance=s["penetration_tolerance"], worst=dict(s["worst"]),
                       backlash=tuple(report["backlash"]),
                       teeth_in_contact=(s["teeth_in_contact_min"], s["teeth_in_contact_max"]),
                       report=report, paths=dict(report.get("paths", {})),
                       warnings=tuple(report.get("warnings", ())))


# ---------------------------------------------------------------------------------------------
# loaded behaviour


def load(analysis: Analysis, torques=None, speeds=None, angles: int | None = None):
    """Load sharing, torsional stiffness (K1, K2, K3), lost motion, efficiency and FS stress
    of ``analysis.design`` (:func:`gearcad.engineering.load.loaded`): ``torques`` output
    torques in N m (default fractions of the rated torque), ``speeds`` input speeds in rpm,
    ``angles`` WG angles of the load-sharing solve (default ``[load] wg_angles``).
    ``gearcad.engineering.load.loaded_section(result)`` is the report's "loaded" data."""
    from gearcad.checks.mesh_gaps import loaded_behaviour

    return loaded_behaviour(analysis, torques, speeds, angles)


# ---------------------------------------------------------------------------------------------
# the main job

STEPS = ("analyze", "build", "check")


def run(design: Design, out_dir, principle: str = "exact", samples: int = 1001,
        formats=("step", "stl", "dxf"), angles: int | None = None, run_3d: bool = True,
        steps=STEPS, progress: Progress = print, parallel: bool = True,
        loaded: bool = True, fs_step=None, cs_step=None) -> dict:
    """The main job: analysis, solids and checks of one design into ``out_dir``
    (``analysis.json``, ``conjugate.png``, the solids, ``check/``); returns what it wrote:
    ``warnings`` (every warning of the design: the analysis and the contact quantities, the
    same list as the check report's) and, with the checks, ``check.summary``
    (``verdict``, ``verdict_text``, ``max_penetration``, ...). :func:`exit_status` of it is
    the command's exit status.

    The solids and the checks need only the analysis, so with ``parallel`` (and where the
    platform forks) the solids are built and exported in a forked worker, started before the
    analysis so that it loads the CAD kernel meanwhile, while this process writes the analysis
    record and runs the checks (with ``loaded``, the loaded behaviour at the rated torque
    joins the report: :func:`load`); the check report is drawn meanwhile and moved into place only
    once the solids are complete, so a failing build leaves the same files behind as in the sequential
    order (``parallel=False``), and the files are the same either way. The mesh check of the
    built parts runs in a forked process of its own, started with the solids worker: it checks
    the flexspline and the circular spline the worker builds (the solids written to STEP)
    while this process runs the 2D stages and the worker exports. The parts are built once: the solids
    worker tessellates the tooth faces of the flexspline and the circular spline it exports
    and hands those meshes over to the mesh check in a temporary folder beside ``out_dir``
    (removed at the end). ``fs_step``,
    ``cs_step``: STEP files the mesh check judges instead of the built parts (as in
    :func:`check`: checked first for being this design's parts, a one-line DesignError or
    BuildError otherwise); the solids are still built and exported from the design."""
    from gearcad.checks.pipeline import contact_section, design_warnings, start_parts_job
    from gearcad.checks.settings import resolve_settings
    from gearcad.files import outputs
    from gearcad.engineering.analysis_report import analysis_record, summary
    from gearcad.engineering.contact import contact_quantities
    from gearcad.core.analysis import theory_agreement

    say = progress or (lambda *_: None)
    out_dir = Path(out_dir)
    result: dict = {"name": design.name, "out": str(out_dir), "warnings": []}
    n = len(steps)
    worker = parts_job = settings = hand = handover = None
    given = fs_step is not None or cs_step is not None
    if "check" in steps:
        # resolved before any work, so that a bad [check] key fails at once
        settings = resolve_settings(design, principle, run_3d, samples, None, angles=angles)
        settings = replace(settings, loaded=loaded)
    if given and (settings is None or not settings.run_3d):
        from gearcad.core.errors import DesignError

        raise DesignError("fs_step/cs_step: the given parts are checked by the mesh check, "
                          "which run_3d=False, [check] parts_check = false or no check step "
                          "turns off")
    if settings is not None and settings.run_3d and "build" in steps \
            and (fs_step is None or cs_step is None):
        # the solids built for the export are the ones the mesh check takes
        from gearcad.checks.parts_job import prepare_for_check
        from gearcad.solids.build import Handover

        out_dir.parent.mkdir(parents=True, exist_ok=True)
        hand = outputs.temp_dir(out_dir, "parts")
        handover = Handover(hand, prepare_for_check(settings))
    try:
        from gearcad.checks.parts_job import needs_kernel

        # a job that reads or builds parts starts now, to load the CAD kernel while this
        # process analyses; one that takes the meshes handed over starts after the analysis
        early = settings is not None and needs_kernel(None, fs_step, cs_step, handover)
        if early:
            parts_job = start_parts_job(settings, fs_step=fs_step, cs_step=cs_step,
                                        parallel=parallel, handover=handover)
        if "build" in steps and "check" in steps and parallel:
            from gearcad.solids.worker import start_build

            # started now, it loads the CAD kernel while this process analyses
            worker = start_build(design, None, out_dir, tuple(formats), progress,
                                 handover=handover)
        say(f"[1/{n}] conjugate analysis ({principle}) ...")
        a = analyze(design, principle, "envelope", samples)
        if worker is not None:
            worker.send_analysis(a)
        if settings is not None and not early:
            parts_job = start_parts_job(settings, fs_step=fs_step, cs_step=cs_step,
                                        parallel=parallel, handover=handover)
        if parts_job is not None:
            if worker is not None:
                parts_job.watch(worker)
            parts_job.send_analysis(a)
        agreement = theory_agreement(a)
        cq = contact_quantities(a)
        say(summary(a, agreement, cq))
        result["warnings"] = design_warnings(a, contact_section(a, cq)[1])
        out_dir.mkdir(parents=True, exist_ok=True)
        outputs.write_json(out_dir / "analysis.json", analysis_record(a, agreement, cq))
        from gearcad.pictures.conjugate import plot_analysis

        plot_analysis(a, out_dir / "conjugate.png")
        say(f"  wrote {out_dir / 'analysis.json'}, {out_dir / 'conjugate.png'}")
        result["analysis"] = {"concave": a.cs.concave.as_dict(),
                              "convex": a.cs.convex.as_dict() if a.cs.convex else None,
                              "root_radius": a.cs.root_radius, "tip_radius": a.cs.tip_radius}
        k = 1
        if "build" in steps:
            k += 1
            say(f"[{k}/{n}] solids ..." + (" (beside the checks)" if worker else ""))
            if worker is None:
                from gearcad.solids.build import build_all

                result["build"] = build_all(design, a, out_dir, formats=tuple(formats),
                                            progress=progress, handover=handover)
        if "check" in steps:
            k += 1
            say(f"[{k}/{n}] meshing checks ...")
            report = _check_job(design, a, out_dir, settings, progress, worker, result, cq,
                                parts_job)
            result["warnings"] = list(report["warnings"])
            # the full report is check/report.json; the job's result keeps the verdict and paths
            result["check"] = {k2: report[k2] for k2 in ("summary", "backlash", "paths",
                                                          "timings_s", "warnings")
                               if k2 in report}
    finally:
        if worker is not None:
            worker.close()
        if parts_job is not None:
            parts_job.close()
        if hand is not None:
            import shutil

            shutil.rmtree(hand, ignore_errors=True)
    return result


def _check_job(design, a, out_dir, settings, progress, worker, result, contact=None,
               parts_job=None) -> dict:
    """The checks (as :func:`gearcad.checks.pipeline.check_all`); with a build ``worker``, the
    report is drawn meanwhile and moved into place once the worker has delivered the solids
    (its error is raised instead, and no report is left)."""
    from gearcad.checks import pipeline

    t0 = time.perf_counter()
    ctx, report = pipeline.evaluate(design, settings, a, progress, contact, parts_job=parts_job)

    def solids_done():
        result["build"] = worker.result()

    # the report is drawn while the solids are exported, and moved in once they are complete
    pipeline.write_report(ctx, report, out_dir, solids_done if worker is not None else None)
    report["timings_s"]["total"] = time.perf_counter() - t0
    return report


def exit_status(result: dict) -> int:
    """The exit status of a job result: 0 when the set meshes (or was not checked), 3 when it
    interferes beyond the tolerance (as :func:`gearcad.checks.pipeline.exit_status`)."""
    from gearcad.checks.pipeline import exit_status as report_status

    check = result.get("check")
    return report_status(check) if check and "summary" in check else 0


# ---------------------------------------------------------------------------------------------
# tooth synthesis

#: the default search budget: evaluations and seconds (whichever runs out first)
DESIGN_EVALS = 480
DESIGN_SECONDS = 150.0
#: the best candidates of the search re-checked in full, at most, before giving up
RECHECKS = 4


@dataclass(frozen=True)
class DesignResult:
    """A synthesised tooth: the template written, its objective, the constraint slacks (mm,
    >= 0 satisfied), the search's account and the full check of the written template."""

    name: str
    template: dict
    objective: float
    terms: dict
    slacks: dict
    meshes: bool                 # the verdict of the full check of the written template
    verdict: str
    claimed: str                 # what the search claimed for it ("meshes" or "interferes")
    evaluations: int
    seconds: float
    stopped: str                 # why the search stopped, in words
    budget_ran_out: bool
    path: Path | None
    history_path: Path | None
    plot_path: Path | None
    check: CheckResult = field(repr=False, default=None)
    check_seconds: float = 0.0   # the re-checks after the search
    summary_path: Path | None = None     # synthesis.json
    #: the margin over the whole face width by the full check, less the tolerance (the search
    #: judged the nominal section)
    margin_kept: bool = True


#: the cheap re-check of the search's candidates: the nominal section by the 2D engine at the
#: check's full angle count, as the search judged it; the candidate that agrees is then
#: checked in full (the whole face width under the coning model, the mesh check of the built
#: parts) with the design's own ``[check]`` settings
SYNTHESIS_CHECK = {"run_3d": False, "coning": False}


def design(size: float | None = None, ratio: float | None = None, lobes: int | None = None, *,
           model: str | None = None, objective=("load-sharing",), base=None,
           margin: float = 0.0, seed: int = 0, budget_evals: int = DESIGN_EVALS,
           budget_seconds: float = DESIGN_SECONDS, jobs: int = 1, out=None,
           name: str | None = None, max_fit: float | None = None,
           on_progress: Callable[[dict], None] | None = None,
           progress: Progress = None, recheck: dict | None = None) -> DesignResult:
    """A double-arc tooth for ``size`` (pitch diameter size/10 in) and ``ratio`` with
    ``lobes`` that meshes over the whole face width with ``margin`` (mm) and is best for
    ``objective`` (one or two of ``load-sharing``, ``backlash``, ``pressure``), searched by
    differential evolution from ``base`` (a template path or dict; default the published
    design) scaled to the module (:mod:`gearcad.checks.synthesis`). Without ``size`` and
    ``ratio`` they are the base's own (its module, z1 and lobes). The written template carries
    the base's ``[modification]`` with the allowance raised to ``margin`` and the automatic
    axial law. The best design is written to ``out`` (a .toml path; with ``design.csv``,
    ``design.png`` and ``synthesis.json`` beside it) and re-checked in full from the written
    file: ``load_design`` + :func:`analyze` + :func:`check` with the design's ``[check]`` (the
    coning sections and the mesh check of the built parts included; ``recheck``: settings of
    :func:`check` that override those, e.g. ``{"run_3d": False}``). One-line DesignError for
    an impossible request (nothing written)."""
    from gearcad.checks import synthesis as syn
    from gearcad.core.design import design_from_dict
    from gearcad.files.templates import load_design, read_toml

    say = progress or (lambda *_: None)
    if base is None:
        base = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"
    raw = base if isinstance(base, dict) else read_toml(Path(base))
    if size is None or ratio is None:
        if size is not None or ratio is not None:
            raise DesignError("size and ratio: give both, or neither (the base's own gear)")
        size, ratio, own_lobes = syn.base_size_ratio(raw)
        lobes = own_lobes if lobes is None else lobes
    lobes = 2 if lobes is None else lobes
    objective = (objective,) if isinstance(objective, str) else tuple(objective)
    req = syn.make_request(raw, size, ratio, lobes, model, objective, margin, name,
                           syn.MAX_FIT if max_fit is None else max_fit)
    out_path = None if out is None else Path(out)
    if out_path is not None and out_path.suffix != ".toml":
        raise DesignError(f"out = {str(out_path)!r}: the template must end in .toml")
    result = syn.search(req, seed=seed, max_evals=budget_evals, max_seconds=budget_seconds,
                        jobs=jobs, progress=on_progress)
    say(f"  search: {len(result.history)} evaluations in {result.seconds:.1f} s, "
        f"{result.stopped}")
    t_check = time.perf_counter()
    # the best candidates of the search that it claims mesh, best first: each whose nominal
    # section agrees at the check's angles is written and checked in full from its file, as a
    # user would, until one meshes over the whole face width; where none does (or the search
    # found no feasible candidate), the best candidate checked is written with its verdict
    valid = [r for r in result.ranked if r["valid"]]
    tried = [r for r in valid if r["feasible"]][:RECHECKS] or valid[:1] or [result.ranked[0]]
    chosen = fallback = None
    for row in tried:
        x = [row[k] for k in syn.PARAMETERS]
        template = syn.template_of(req, x)
        claimed = syn.claimed_verdict(row)
        try:
            # the candidate as written (read back from its file, as a user would), analysed
            # once for both checks
            written = load_design(_write_template(out_path, template, req, result)) \
                if out_path is not None else design_from_dict(template)
            a = analyze(written)
            if check(a, **SYNTHESIS_CHECK).verdict != claimed and fallback is not None:
                continue
            say(f"  full check of candidate {row.get('eval')}: the whole face width and the "
                "built parts")
            full = check(a, **(recheck or {}))
        except GearcadError:
            continue
        if full.meshes and claimed == "meshes":
            chosen = (row, template, claimed, full)
            break
        fallback = fallback or (row, template, claimed, full)
    chosen = chosen or fallback
    if chosen is None:
        raise SolveError("synthesis: no candidate of the search is a valid tooth "
                         f"({result.ranked[0].get('error', '')})")
    row, template, claimed, full = chosen
    paths = {"toml": None, "csv": None, "png": None, "json": None}
    if out_path is not None:
        paths = _write_design(out_path, template, req, result, row)
    r = DesignResult(
        name=req.name, template=template, objective=row.get("objective", math.nan),
        terms={k[5:]: v for k, v in row.items() if k.startswith("term_")},
        slacks={k[6:]: v for k, v in row.items() if k.startswith("slack_")},
        meshes=full.meshes, verdict=full.verdict, claimed=claimed,
        evaluations=len(result.history), seconds=result.seconds, stopped=result.stopped,
        budget_ran_out=result.budget_ran_out, path=paths["toml"], history_path=paths["csv"],
        plot_path=paths["png"], check=full, check_seconds=time.perf_counter() - t_check,
        summary_path=paths["json"],
        margin_kept=bool(full.min_clearance >= req.margin - full.tolerance))
    if out_path is not None:
        from gearcad.files.outputs import write_json

        write_json(paths["json"], synthesis_summary(r, req, row))
    return r


def synthesis_summary(r: DesignResult, req, row: dict) -> dict:
    """``synthesis.json``: what was asked, what the search found and what the full check of
    the written template says (lengths mm, clearances um)."""
    from gearcad.checks import synthesis as syn

    t, wg = r.template["tooth"], r.template["wave_generator"]
    return {"name": r.name, "size": req.size, "ratio": req.ratio, "lobes": req.lobes,
            "module_mm": req.module, "objectives": list(req.objectives),
            "objective": r.objective, "terms": r.terms,
            "slacks_um": {k: v * 1e3 for k, v in r.slacks.items()},
            "margin_um": req.margin * 1e3,
            "parameters": {k: (wg[k] if k == "kappa" else t[k]) for k in syn.PARAMETERS},
            "derived": {"lf": t["lf"], "Xf": t["Xf"]},
            "modification": dict(r.template.get("modification") or {}),
            "evaluations": r.evaluations, "search_seconds": r.seconds,
            "check_seconds": r.check_seconds, "stopped": r.stopped,
            "budget_ran_out": r.budget_ran_out, "candidate_eval": row.get("eval"),
            "feasible": bool(row.get("feasible")),
            "claimed": r.claimed, "verdict": r.verdict, "meshes": r.meshes,
            "verdict_text": r.check.verdict_text,
            "min_clearance_um": r.check.min_clearance * 1e3,
            "tolerance_um": r.check.tolerance * 1e3,
            "margin_kept": r.margin_kept}


def _write_template(out_path: Path, template: dict, req, result) -> Path:
    import tomli_w

    from gearcad.files.outputs import checked_output, write_text

    target = checked_output(out_path)
    mod = template.get("modification") or {}
    head = (f"# {req.name}: a synthesised double-arc tooth (gearcad design), size {req.size:g}, "
            f"ratio {req.ratio:g}, {req.lobes} lobes.\n"
            f"# Objective {', '.join(req.objectives)}; search: {len(result.history)} "
            f"evaluations, {result.stopped}.\n"
            "# The concave centre (lf, Xf) is derived so that the tooth is exactly G1.\n"
            f"# [modification]: axial {mod.get('axial', 'none')!r}, backlash allowance "
            f"{mod.get('backlash_allowance', 0.0):g} um (the margin asked for: "
            f"{req.margin * 1e3:g} um).\n")
    write_text(target, head + tomli_w.dumps(template))
    return target


def _write_design(out_path: Path, template: dict, req, result, row) -> dict:
    import csv
    import io

    from gearcad.checks import synthesis as syn
    from gearcad.files.outputs import write_text
    from gearcad.pictures.synthesis import plot_history

    target = _write_template(out_path, template, req, result)
    rows = list(result.history)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in cols})
    csv_path = write_text(target.with_name("design.csv"), buf.getvalue())
    pareto = names = None
    if len(req.objectives) == 2:
        names = req.objectives
        ok = [r for r in rows if r.get("feasible")]
        front = syn.pareto_front(rows, names)
        pareto = ([(r[f"term_{names[0]}"], r[f"term_{names[1]}"]) for r in ok],
                  [(r[f"term_{names[0]}"], r[f"term_{names[1]}"]) for r in front])
    png = plot_history(target.with_name("design.png"), [r["eval"] for r in rows],
                       [r["objective"] if r.get("feasible") else math.nan for r in rows],
                       [bool(r.get("feasible")) for r in rows], req.name, pareto, names)
    return {"toml": target, "csv": csv_path, "png": png,
            "json": target.with_name("synthesis.json")}
