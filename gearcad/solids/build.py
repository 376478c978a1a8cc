"""``gearcad build TEMPLATE``: the solids and their exports into ``out/<name>/``.

Files: ``flexspline.step``, ``circular_spline.step``, ``wave_generator.step``,
``assembly.step``, ``<part>.stl`` (binary), ``profiles.dxf`` and ``design.json``. Everything is
written into a temporary folder first and moved into place only when all of it is complete, so
a failure leaves no file behind (and other files already in the folder are left alone).
"""

from __future__ import annotations

import math
import os
import shutil
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

from gearcad.files.outputs import new_file_mode, temp_dir, write_json
from gearcad.core.errors import BuildError, DesignError, one_line
from gearcad.solids.dims import PART_NAMES

FORMATS = ("step", "stl", "dxf", "drawing", "cutting")
DEFAULT_FORMATS = ("step", "stl", "dxf")


def _formats(text) -> tuple[str, ...]:
    if isinstance(text, str):
        items = [t.strip().lower() for t in text.split(",") if t.strip()]
    else:
        items = [str(t).lower() for t in text]
    bad = [t for t in items if t not in FORMATS]
    if bad:
        raise DesignError(f"--formats {','.join(items)}: unknown format {bad[0]!r} "
                          f"(known: {', '.join(FORMATS)})")
    return tuple(dict.fromkeys(items))


def _bbox(shape) -> list:
    bb = shape.bounding_box(optimal=False)   # enlarged by the shape tolerance (1e-7 mm)
    return [[bb.min.X, bb.min.Y, bb.min.Z], [bb.max.X, bb.max.Y, bb.max.Z]]


def solid_volume(part) -> float:
    """Volume of a part as measured when it was built (the WG: cam plus bearing ring), mm^3."""
    vol = getattr(part, "volume_brep", None)
    if vol is None:
        kids = [k for k in (part.cam, getattr(part, "bearing", None)) if k is not None]
        vol = sum(k.volume_brep for k in kids)
    return vol


def solid_records(parts: dict) -> dict:
    """What design.json says of each part present in ``parts``: volume, bounding box, faces and
    the part's own dimensions."""
    solids = {}
    for name, part in parts.items():
        # validity was checked (BRepCheck_Analyzer, as is_valid) when each solid was built
        solids[name] = {"volume_mm3": solid_volume(part), "bbox_mm": _bbox(part),
                        "faces": len(part.faces()), "valid": True}
    if "flexspline" in parts:
        fs = parts["flexspline"]
        solids["flexspline"].update(z=fs.z, pitch_radius=fs.pitch_radius,
                                    root_radius=fs.root_radius, tip_radius=fs.tip_radius,
                                    bore_radius=fs.bore_radius, neutral_radius=fs.neutral_radius)
    if "circular_spline" in parts:
        csp = parts["circular_spline"]
        solids["circular_spline"].update(z=csp.z, pitch_radius=csp.pitch_radius,
                                         root_radius=csp.root_radius, tip_radius=csp.tip_radius,
                                         outer_radius=csp.outer_radius,
                                         flanks="exact spline" if csp.exact_spline
                                         else "fitted arcs")
    if "wave_generator" in parts:
        cam = parts["wave_generator"].cam
        solids["wave_generator"].update(cam_major_radius=cam.major_radius,
                                        cam_minor_radius=cam.minor_radius,
                                        cam_profile_max_error_mm=cam.profile_error,
                                        cam_arcs=len(cam.pieces))
    return solids


def outline_checks(parts: dict) -> dict:
    return {n: parts[n].outline_check.as_dict() for n in ("flexspline", "circular_spline")
            if n in parts}


def design_record(design, analysis, dims, solids, checks, files, stl_tol, timings) -> dict:
    """Everything design.json holds: every input, every derived value, the fitted CS arcs and
    the arc gap, the resolved part dimensions and what the solids measure (``solids``: the
    :func:`solid_records` of the three parts)."""
    tooth = asdict(design.tooth)
    tooth["delta_L_deg"] = math.degrees(design.tooth.delta_L)
    tooth["hf"] = design.tooth.hf
    cs = analysis.cs
    solids = {n: solids[n] for n in PART_NAMES}
    return {
        "name": design.name,
        "units": {"length": "mm", "angle": "rad (keys ending _deg: degrees)"},
        "inputs": {
            # the design's own template (a variant made with Design.replace differs from the
            # file it came from, which template_path names)
            "template_path": design.source, "template": design.to_dict(),
            "module": design.module, "z1": design.z1, "z2": design.z2, "model": design.model,
            "lobes": design.lobes, "w0": design.w0,
            "preserve_neutral_length": design.preserve_neutral_length, "tooth": tooth,
            "g1_tolerance": design.g1_tolerance, "root_clearance": design.root_clearance,
            "cs_tip_radius": design.cs_tip_radius, "max_arc_gap": design.max_arc_gap,
            "offsets_derived": design.offsets_derived, "parts": design.parts,
            "principle": analysis.principle, "theory": analysis.theory,
        },
        "derived": analysis.derived(),
        "cs_flank": cs.as_dict(),
        "arc_gap_mm": cs.gap, "arc_gap_kind": cs.gap_kind,
        "part_dims": dims.as_dict(),
        # the tooth modification the flexspline carries, in numbers a drawing can carry (um,
        # um per mm, the taper angles in degrees); None without one
        "modification": (analysis.modification.as_dict()
                         if analysis.modification is not None and analysis.modification.any
                         else None),
        "outline_checks": checks,
        "solids": solids,
        "stl": {"flank_tolerance_mm": stl_tol[0], "body_tolerance_mm": stl_tol[1],
                "angular_tolerance_rad": stl_tol[2]},
        "files": sorted(files),
        "timings_s": timings,
    }


#: rough cost of each export on the reference (s), to share the exports between two processes
_COST = {"flexspline.stl": 2.5, "circular_spline.stl": 1.7, "flexspline.step": 0.45,
         "circular_spline.step": 0.45, "wave_generator.step": 0.45, "profiles.dxf": 0.4}


def fs_band(fs, dims) -> tuple[float, float]:
    """The radii between which the FS is meshed finely: its root to its tip circle, over every
    section a modified rim is built through (the axial law moves both along the face)."""
    lo, hi = dims.flexspline.r_root, dims.flexspline.r_tip
    for s in getattr(getattr(fs, "rim", None), "sections", None) or ():
        lo, hi = min(lo, s["root_radius"]), max(hi, s["tip_radius"])
    return lo - 1e-6, hi + 1e-6


def export_jobs(formats, parts, dims, analysis, tmp: Path, fine: float, coarse: float) -> dict:
    """{file name: a function that writes it into ``tmp``}, in the order of the formats."""
    from gearcad.solids import export as E

    jobs = {}
    if "step" in formats:
        for name in PART_NAMES:
            if name in parts:
                jobs[f"{name}.step"] = (lambda n=name: E.export_step(parts[n], tmp / f"{n}.step"))
    if "stl" in formats:
        bands = {"flexspline": fs_band(parts.get("flexspline"), dims),
                 "circular_spline": (dims.circular_spline.r_tip - 1e-6,
                                     dims.circular_spline.r_root + 1e-6),
                 "wave_generator": None}
        bodies = {n: parts[n] for n in ("flexspline", "circular_spline") if n in parts}
        if "wave_generator" in parts:
            bodies["wave_generator"] = parts["wave_generator"].cam
        if getattr(parts.get("wave_generator"), "bearing", None) is not None:
            # its own file: cam and ring share the cam surface, one mesh would not be
            # a closed manifold
            bodies["wave_generator_bearing"] = parts["wave_generator"].bearing
            bands["wave_generator_bearing"] = None
        for name, body in bodies.items():
            jobs[f"{name}.stl"] = (lambda n=name, b=body: E.export_stl(b, tmp / f"{n}.stl",
                                                                      bands[n], fine, coarse))
    # the files drawn from the analysis alone go with the circular spline: in the split build
    # that half is the shorter one
    if "dxf" in formats and "circular_spline" in parts:
        jobs["profiles.dxf"] = lambda: E.export_dxf(analysis, tmp / "profiles.dxf")
    if "drawing" in formats and "circular_spline" in parts:
        jobs.update(drawing_jobs(analysis, dims, tmp))
    if "cutting" in formats and "circular_spline" in parts:
        jobs["cs_space_cut.dxf"] = lambda: E.export_cutting_dxf(analysis,
                                                                tmp / "cs_space_cut.dxf")
        jobs["cs_flank_points.csv"] = lambda: E.export_flank_points(analysis,
                                                                    tmp / "cs_flank_points.csv")
    return jobs


def drawing_jobs(analysis, dims, tmp: Path) -> dict:
    """``tooth_data.json`` and, per toothed part, ``<part>_drawing.pdf``, ``.svg``, ``.dxf``."""
    import functools
    import json

    from gearcad.core.tooth_data import tooth_data
    from gearcad.files.outputs import atomic_path
    from gearcad.solids import drawing as D

    data = functools.cache(lambda: tooth_data(analysis))

    def write_json_file():
        with atomic_path(tmp / "tooth_data.json") as t:
            Path(t).write_text(json.dumps(data(), indent=2) + "\n")

    jobs = {"tooth_data.json": write_json_file}
    for part in ("flexspline", "circular_spline"):
        for ext in ("pdf", "svg"):
            jobs[f"{part}_drawing.{ext}"] = (lambda p=part, e=ext: D.write_drawing(
                analysis, dims, data(), p, tmp, (e,)))
        jobs[f"{part}_drawing.dxf"] = (lambda p=part: D.write_drawing_dxf(
            analysis, dims, data(), p, tmp / f"{p}_drawing.dxf"))
    return jobs


def write_assembly_step(parts: dict, tmp: Path) -> float:
    """``assembly.step`` composed from the part files already in ``tmp``
    (:mod:`gearcad.solids.step_assembly`), or through the STEP translator where a part file is
    not in the layout it composes from. Returns the seconds it took."""
    from gearcad.solids import export as E
    from gearcad.solids.step_assembly import LayoutError, write_assembly

    t = time.perf_counter()
    try:
        write_assembly([tmp / f"{n}.step" for n in PART_NAMES], tmp / "assembly.step",
                       E.ASSEMBLY_NAME)
    except LayoutError:
        E.export_step(E.assembly(parts), tmp / "assembly.step")
    return time.perf_counter() - t


def can_fork() -> bool:
    """Whether work can be shared with forked processes on this platform."""
    import multiprocessing
    import sys

    return "fork" in multiprocessing.get_all_start_methods() and sys.platform != "win32"


def _timed(jobs: dict, names=None) -> dict:
    out = {}
    for n in (jobs if names is None else names):
        t = time.perf_counter()
        jobs[n]()
        out[n] = time.perf_counter() - t
    return out


def run_jobs(jobs: dict, parallel: bool = True) -> dict:
    """Run the export jobs; returns {file name: seconds} (and ``_wall``). With ``parallel``
    the jobs are shared by their rough cost between this process and a forked child (the
    parts are inherited, nothing is copied back but the timings): the STEP writer and the
    mesher are single-threaded, so the two halves run on the two cores (:func:`forked`; the
    child keeps off OCCT's thread pool, see :mod:`gearcad.solids.imports`). An error in either
    half is raised here; the files are all in the caller's temporary folder."""
    t0 = time.perf_counter()
    names = list(jobs)
    if not parallel or len(names) < 2 or not can_fork():
        out = _timed(jobs, names)
        out["_wall"] = time.perf_counter() - t0
        return out
    mine, theirs, load = [], [], [0.0, 0.0]
    for n in sorted(names, key=lambda n: -_COST.get(n, 0.2)):
        k = 0 if load[0] <= load[1] else 1
        (mine, theirs)[k].append(n)
        load[k] += _COST.get(n, 0.2)
    mine.sort(key=names.index)
    theirs.sort(key=names.index)
    with forked(_child_jobs, jobs, theirs) as theirs_done:
        out = _timed(jobs, mine)
        payload = theirs_done()
    out.update(payload)
    out["_wall"] = time.perf_counter() - t0
    return out


@contextmanager
def forked(target, *args):
    """Run ``target(conn, *args)`` in a forked child (a daemon: it starts no process of its
    own) while the block runs; yields a function that waits for the child's payload, or raises
    its error (its own DesignError or BuildError, any other as its first line). The child is
    stopped if the block fails, and always joined."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=target, args=(send, *args), daemon=True)
    proc.start()
    send.close()

    def result():
        try:
            kind, payload = recv.recv()
        except EOFError:
            kind, payload = "error", f"the forked half ended (exit code {proc.exitcode})"
        if kind == "error":
            # a kernel or IO failure arrives as its message: build_all words it as its own
            raise RuntimeError(payload) if isinstance(payload, str) else payload
        return payload

    try:
        yield result
    except BaseException:
        proc.terminate()
        raise
    finally:
        proc.join()
        recv.close()


def _send_error(conn, exc: BaseException) -> None:
    """A forked child's failure for its parent: the project's own errors as they are, any
    other as its first line (the parent words it as its own)."""
    conn.send(("error", exc if isinstance(exc, (BuildError, DesignError)) else one_line(exc)))


def _child_jobs(conn, jobs, names):
    try:
        conn.send(("ok", _timed(jobs, names)))
    except BaseException as exc:  # noqa: BLE001 - raised again in the parent
        _send_error(conn, exc)
    finally:
        conn.close()


def load_kernel() -> None:
    """Import the CAD kernel and the modules that build and export the parts (what a worker
    does while the analysis runs elsewhere)."""
    from gearcad.solids import export, parts  # noqa: F401


#: the toothed parts the mesh check of the built parts takes (:func:`hand_over`)
HANDED_OVER = ("flexspline", "circular_spline")


@dataclass(frozen=True)
class Handover:
    """Where the toothed parts go to the mesh check of the built parts running beside: a
    ``folder``, and ``prepare(role, shape, analysis)``, which turns a part (its OCP shape)
    into the plain arrays the check takes (``{name: ndarray}``, written as ``<role>.npz``),
    so that the check's process needs no CAD kernel. Without ``prepare`` the B-rep itself is
    written (``<role>.brep``)."""

    folder: Path
    prepare: Callable | None = None


def _handover_folder(handover):
    return handover.folder if isinstance(handover, Handover) else handover


def hand_over(handover, parts: dict, analysis=None) -> None:
    """Write each toothed part of ``parts`` into the handover folder (a :class:`Handover` or
    a folder): the arrays of its ``prepare`` as ``<part>.npz``, else the B-rep as
    ``<part>.brep`` (OCCT's binary format: the exact geometry, no triangulation), each file
    whole or not at all, so that the mesh check of the built parts, running in a process of
    its own, takes the solids exported here instead of building them again. None: nothing to
    do."""
    if handover is None:
        return
    folder = Path(_handover_folder(handover))
    prepare = handover.prepare if isinstance(handover, Handover) else None
    for name in HANDED_OVER:
        if name not in parts:
            continue
        if prepare is not None:
            import numpy as np

            final = folder / f"{name}.npz"
            tmp = final.with_name(f".{name}.part.npz")
            np.savez(tmp, **prepare(name, parts[name].wrapped, analysis))
            os.replace(tmp, final)
            continue
        from OCP.BinTools import BinTools, BinTools_FormatVersion

        final = folder / f"{name}.brep"
        tmp = final.with_name(f".{name}.brep.part")
        if not BinTools.Write_s(parts[name].wrapped, str(tmp), False, False,
                                BinTools_FormatVersion.BinTools_FormatVersion_CURRENT):
            raise BuildError(f"{name}: its B-rep could not be handed to the mesh check")
        os.replace(tmp, final)


def hand_over_failed(handover, message: str) -> None:
    """Tell the mesh check waiting on the handover folder that the parts will not come."""
    folder = _handover_folder(handover)
    if folder is not None:
        try:
            (Path(folder) / "failed").write_text(one_line(message) + "\n", encoding="utf-8")
        except OSError:
            pass                                    # the caller has removed the folder


def make_parts(design, analysis, progress=print):
    """The part dimensions and the three parts (build123d objects, each checked valid when
    built). Returns (dims, parts, outline checks, seconds)."""
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    say = progress or (lambda *_: None)
    t0 = time.perf_counter()
    dims = part_dims(design, analysis)
    say(f"building {design.name}: FS {design.z1} teeth, CS {design.z2} teeth")
    parts = build_parts(analysis, dims, say)
    return dims, parts, outline_checks(parts), time.perf_counter() - t0


def build_all(design, analysis, out_dir, formats=DEFAULT_FORMATS, stl_tolerance=None,
              progress=print, built=None, parallel: bool = True, handover=None) -> dict:
    """Build the three parts and write the requested exports into ``out_dir`` (the design's
    folder, e.g. ``out/<name>``; files land directly in it). Returns {file kind: Path}.
    ``built``: the result of :func:`make_parts`, when the parts are already built.

    All files are written into a temporary folder beside ``out_dir`` and moved in only when
    every one of them is complete; on any error nothing is left behind. Raises DesignError for
    bad part dimensions and BuildError for kernel failures (one line each).

    With ``parallel`` (and where the platform forks) the work is shared with a forked process:
    the parts not yet built are built in two halves, the flexspline here and the circular
    spline and wave generator there, each half writing its own exports (:func:`split_build`;
    the second half also composes the assembly from the part files as soon as the
    flexspline's is written); parts already built share their exports (:func:`run_jobs`), and
    the assembly is composed from the part files once they are done. The files are the same
    either way.

    ``handover``: a :class:`Handover` (or a folder) where each toothed part is handed over as
    soon as it is built (:func:`hand_over`), for the mesh check of the built parts running
    beside."""
    from gearcad.solids import export as E

    say = progress or (lambda *_: None)
    formats = _formats(formats)
    fine = E.STL_FLANK_TOLERANCE if stl_tolerance is None else float(stl_tolerance)
    if not fine > 0:
        raise DesignError(f"--stl-tolerance {stl_tolerance}: must be > 0")
    coarse = max(E.STL_BODY_TOLERANCE, fine)
    timings = {}
    t0 = time.perf_counter()
    split = built is None and parallel and can_fork()
    if split:
        from gearcad.solids.dims import part_dims

        dims = part_dims(design, analysis)
        say(f"building {design.name}: FS {design.z1} teeth, CS {design.z2} teeth")
    else:
        dims, parts, checks, timings["solids"] = built or make_parts(design, analysis, say)
        hand_over(handover, parts, analysis)
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_dir(out_dir, "build")
    try:
        if split:
            parts, solids, checks, seconds, timings["solids"] = split_build(
                analysis, dims, formats, tmp, fine, coarse, say, handover)
        else:
            seconds = run_jobs(export_jobs(formats, parts, dims, analysis, tmp, fine, coarse),
                               parallel)
            solids = solid_records(parts)
        if "step" in formats and "assembly.step" not in seconds:
            seconds["assembly.step"] = write_assembly_step(parts, tmp)
        for fmt, label in (("step", "STEP: 3 parts + assembly"),
                           ("stl", f"STL: flank tolerance {fine:g} mm, body {coarse:g} mm"),
                           ("dxf", "DXF: FS and CS outlines"),
                           ("drawing", "drawings and tooth data"),
                           ("cutting", "cutting data: CS tooth space DXF, flank points CSV")):
            if fmt in formats:
                ends = {"drawing": ("_drawing.pdf", "_drawing.svg", "_drawing.dxf",
                                    "tooth_data.json"),
                        "cutting": ("cs_space_cut.dxf", "cs_flank_points.csv")}.get(
                    fmt, ("." + fmt,))
                timings[fmt] = sum(t for n, t in seconds.items() if n.endswith(ends))
                say(f"  {label}, {timings[fmt]:.2f} s")
        if "_wall" in seconds:
            timings["exports_wall"] = seconds["_wall"]
        names = sorted(n for n in seconds if not n.startswith("_")) + ["design.json"]
        written = {n: out_dir / n for n in names}
        timings["total"] = time.perf_counter() - t0
        rec = design_record(design, analysis, dims, solids, checks, written,
                            (fine, coarse, E.STL_ANGULAR_TOLERANCE), timings)
        write_json(tmp / "design.json", rec)
        out_dir.mkdir(parents=True, exist_ok=True)
        mode = new_file_mode()
        for name, final in written.items():
            os.chmod(tmp / name, mode)
            os.replace(tmp / name, final)
    except KeyboardInterrupt:
        raise
    except (DesignError, BuildError):
        raise
    except Exception as exc:  # kernel/IO failure while exporting: one line, no traceback
        raise BuildError(f"{design.name}: export failed ({one_line(exc)})") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    say(f"wrote {len(written)} files to {out_dir} in {time.perf_counter() - t0:.2f} s")
    return written


#: the half of the parts built in the forked process of :func:`split_build`
FORKED_PARTS = ("circular_spline", "wave_generator")


def split_build(analysis, dims, formats, tmp: Path, fine: float, coarse: float, say,
                handover=None):
    """The parts built and exported in two processes: the flexspline here, the circular spline
    and the wave generator (and the files drawn from the analysis: DXF, drawings; and the
    assembly, composed once the flexspline's STEP file is written) in a forked child, which
    sends back its timings,
    what design.json says of its parts and its progress lines. Returns (the parts built here,
    the solid records of all three, the outline checks, {file: seconds}, solids seconds).
    Each half hands its toothed part over as soon as it is built (:func:`hand_over`)."""
    from gearcad.solids.parts import build_parts

    t0 = time.perf_counter()
    with forked(_child_parts, analysis, dims, formats, tmp, fine, coarse,
                handover) as theirs_done:
        mine = build_parts(analysis, dims, say, names=("flexspline",))
        t_mine = time.perf_counter() - t0
        hand_over(handover, mine, analysis)
        seconds = _timed(export_jobs(formats, mine, dims, analysis, tmp, fine, coarse))
        payload = theirs_done()
    lines, theirs, solids, checks, t_theirs = payload
    for line in lines:
        say(line)
    seconds.update(theirs)
    seconds["_wall"] = time.perf_counter() - t0
    solids.update(solid_records(mine))
    checks.update(outline_checks(mine))
    return mine, solids, checks, seconds, max(t_mine, t_theirs)


#: seconds between looks for the flexspline's STEP file (:func:`_assembly_when_ready`)
POLL = 0.02


def _assembly_when_ready(tmp: Path) -> dict:
    """In the circular spline's half of the split build, once its own files are written:
    compose ``assembly.step`` as soon as the flexspline's file is in place (the other half
    writes it, atomically, before its STL), so that the composition runs beside that STL
    instead of after it. Returns {"assembly.step": seconds}, or {} where the file is not
    composed here (the other half has ended, or the part files are not in the layout the
    composition reads): :func:`build_all` then writes it as before."""
    from gearcad.solids import export as E
    from gearcad.solids.step_assembly import LayoutError, write_assembly

    parent = os.getppid()
    fs = tmp / "flexspline.step"
    while not fs.is_file():
        if os.getppid() != parent or not tmp.is_dir():
            return {}
        time.sleep(POLL)
    t = time.perf_counter()
    try:
        write_assembly([tmp / f"{n}.step" for n in PART_NAMES], tmp / "assembly.step",
                       E.ASSEMBLY_NAME)
    except LayoutError:
        return {}
    return {"assembly.step": time.perf_counter() - t}


def _child_parts(conn, analysis, dims, formats, tmp, fine, coarse, handover=None):
    from gearcad.solids.parts import build_parts

    try:
        lines = []
        t = time.perf_counter()
        parts = build_parts(analysis, dims, lines.append, names=FORKED_PARTS)
        t_parts = time.perf_counter() - t
        hand_over(handover, parts, analysis)
        seconds = _timed(export_jobs(formats, parts, dims, analysis, tmp, fine, coarse))
        if "step" in formats:
            seconds.update(_assembly_when_ready(Path(tmp)))
        conn.send(("ok", (lines, seconds, solid_records(parts), outline_checks(parts),
                          t_parts)))
    except BaseException as exc:  # noqa: BLE001 - raised again in the parent
        _send_error(conn, exc)
    finally:
        conn.close()
