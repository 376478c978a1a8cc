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
import tomllib
from dataclasses import asdict
from pathlib import Path

from gearcad.core.outputs import temp_dir, write_json
from gearcad.core.errors import BuildError, DesignError

FORMATS = ("step", "stl", "dxf")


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


def design_record(design, analysis, dims, parts, checks, files, stl_tol, timings) -> dict:
    """Everything design.json holds: every input, every derived value, the fitted CS arcs and
    the arc gap, the resolved part dimensions and what the solids measure."""
    tooth = asdict(design.tooth)
    tooth["delta_L_deg"] = math.degrees(design.tooth.delta_L)
    tooth["hf"] = design.tooth.hf
    template = None
    if design.source and Path(design.source).is_file():
        template = tomllib.loads(Path(design.source).read_text(encoding="utf-8"))
    cs = analysis.cs
    solids = {}
    for name, part in parts.items():
        # validity was checked (BRepCheck_Analyzer, as is_valid) when each solid was built
        solids[name] = {"volume_mm3": solid_volume(part), "bbox_mm": _bbox(part),
                        "faces": len(part.faces()), "valid": True}
    fs, csp = parts["flexspline"], parts["circular_spline"]
    solids["flexspline"].update(z=fs.z, pitch_radius=fs.pitch_radius, root_radius=fs.root_radius,
                                tip_radius=fs.tip_radius, bore_radius=fs.bore_radius,
                                neutral_radius=fs.neutral_radius)
    solids["circular_spline"].update(z=csp.z, pitch_radius=csp.pitch_radius,
                                     root_radius=csp.root_radius, tip_radius=csp.tip_radius,
                                     outer_radius=csp.outer_radius,
                                     flanks="exact spline" if csp.exact_spline else "fitted arcs")
    cam = parts["wave_generator"].cam
    solids["wave_generator"].update(cam_major_radius=cam.major_radius,
                                    cam_minor_radius=cam.minor_radius,
                                    cam_profile_max_error_mm=cam.profile_error,
                                    cam_arcs=len(cam.pieces))
    return {
        "name": design.name,
        "units": {"length": "mm", "angle": "rad (keys ending _deg: degrees)"},
        "inputs": {
            "template_path": design.source, "template": template,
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
        "outline_checks": checks,
        "solids": solids,
        "stl": {"flank_tolerance_mm": stl_tol[0], "body_tolerance_mm": stl_tol[1],
                "angular_tolerance_rad": stl_tol[2]},
        "files": sorted(files),
        "timings_s": timings,
    }


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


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
    checks = {"flexspline": parts["flexspline"].outline_check.as_dict(),
              "circular_spline": parts["circular_spline"].outline_check.as_dict()}
    return dims, parts, checks, time.perf_counter() - t0


def build_all(design, analysis, out_dir, formats=FORMATS, stl_tolerance=None,
              progress=print, built=None) -> dict:
    """Build the three parts and write the requested exports into ``out_dir`` (the design's
    folder, e.g. ``out/<name>``; files land directly in it). Returns {file kind: Path}.
    ``built``: the result of :func:`make_parts`, when the parts are already built.

    All files are written into a temporary folder beside ``out_dir`` and moved in only when
    every one of them is complete; on any error nothing is left behind. Raises DesignError for
    bad part dimensions and BuildError for kernel failures (one line each)."""
    from gearcad.solids import export as E

    say = progress or (lambda *_: None)
    formats = _formats(formats)
    fine = E.STL_FLANK_TOLERANCE if stl_tolerance is None else float(stl_tolerance)
    if not fine > 0:
        raise DesignError(f"--stl-tolerance {stl_tolerance}: must be > 0")
    coarse = max(E.STL_BODY_TOLERANCE, fine)
    timings = {}
    t0 = time.perf_counter()
    dims, parts, checks, t_solids = built or make_parts(design, analysis, say)
    timings["solids"] = t_solids
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_dir(out_dir, "build")
    written: dict[str, Path] = {}
    try:
        if "step" in formats:
            t = time.perf_counter()
            for name in ("flexspline", "circular_spline", "wave_generator"):
                E.export_step(parts[name], tmp / f"{name}.step")
                written[f"{name}.step"] = out_dir / f"{name}.step"
            E.export_step(E.assembly(parts), tmp / "assembly.step", pcurves=False)
            written["assembly.step"] = out_dir / "assembly.step"
            timings["step"] = time.perf_counter() - t
            say(f"  STEP: 3 parts + assembly, {timings['step']:.2f} s")
        if "stl" in formats:
            t = time.perf_counter()
            bands = {"flexspline": (dims.flexspline.r_root - 1e-6, dims.flexspline.r_tip + 1e-6),
                     "circular_spline": (dims.circular_spline.r_tip - 1e-6,
                                         dims.circular_spline.r_root + 1e-6),
                     "wave_generator": None}
            bodies = {"flexspline": parts["flexspline"],
                      "circular_spline": parts["circular_spline"],
                      "wave_generator": parts["wave_generator"].cam}
            if getattr(parts["wave_generator"], "bearing", None) is not None:
                # its own file: cam and ring share the cam surface, one mesh would not be
                # a closed manifold
                bodies["wave_generator_bearing"] = parts["wave_generator"].bearing
                bands["wave_generator_bearing"] = None
            for name, body in bodies.items():
                E.export_stl(body, tmp / f"{name}.stl", bands[name], fine, coarse)
                written[f"{name}.stl"] = out_dir / f"{name}.stl"
            timings["stl"] = time.perf_counter() - t
            say(f"  STL: flank tolerance {fine:g} mm, body {coarse:g} mm, "
                f"{timings['stl']:.2f} s")
        if "dxf" in formats:
            t = time.perf_counter()
            E.export_dxf(analysis, tmp / "profiles.dxf")
            written["profiles.dxf"] = out_dir / "profiles.dxf"
            timings["dxf"] = time.perf_counter() - t
            say(f"  DXF: FS and CS outlines, {timings['dxf']:.2f} s")
        written["design.json"] = out_dir / "design.json"
        timings["total"] = time.perf_counter() - t0
        rec = design_record(design, analysis, dims, parts, checks, written,
                            (fine, coarse, E.STL_ANGULAR_TOLERANCE), timings)
        write_json(tmp / "design.json", rec)
        out_dir.mkdir(parents=True, exist_ok=True)
        mode = 0o666 & ~_umask()
        for name, final in written.items():
            os.chmod(tmp / name, mode)
            os.replace(tmp / name, final)
    except KeyboardInterrupt:
        raise
    except (DesignError, BuildError):
        raise
    except Exception as exc:  # kernel/IO failure while exporting: one line, no traceback
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BuildError(f"{design.name}: export failed ({msg})") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    say(f"wrote {len(written)} files to {out_dir} in {time.perf_counter() - t0:.2f} s")
    return written


