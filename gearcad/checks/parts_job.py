"""The mesh check of the built parts (:func:`gearcad.checks.parts_check.check_parts`) as a job
that runs beside the 2D stages of the check.

The job takes the flexspline and the circular spline from one of four places, per part: a
STEP file given by the designer (read and checked by :mod:`gearcad.checks.parts_input`), a
solid the caller already built (``built``: the API's :class:`gearcad.api.Parts`), the solids
the main job exports, handed over by its solids worker in a folder (``handover``:
:class:`gearcad.solids.build.Handover`, waited for; the worker tessellates the tooth faces
near +y as soon as a part is built, :func:`prepare_for_check`, and hands over those arrays),
or a fresh build by the solids layer (:func:`gearcad.solids.parts.build_parts`: the same
construction, from the same analysis, as the B-rep written to ``flexspline.step`` and
``circular_spline.step``).

Where the platform forks, the job runs in a forked process: started before the analysis, it
loads the CAD kernel while the caller analyses where it has a part to build or read (with the
arrays handed over it needs numpy only), then runs the mesh check and draws the frames of the
animation from the same section polylines, while the caller runs the 2D stages. The result
comes back pickled (numpy arrays). Without a fork the job runs in the caller when its result
is asked for.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time

import numpy as np

#: frames of the animation over one lobe period of the tooth pattern
FRAMES = 36
#: FS teeth drawn in the animation: tooth 0 and its neighbours
ANIMATED_TEETH = (-1, 0, 1)


def check_kwargs(settings) -> dict:
    """The keywords of :func:`check_parts` from the check settings: with coning, the
    ``sections`` axial sections under the coning model; without, the nominal section only."""
    return dict(levels=settings.sections if settings.coning else 1,
                angles=settings.angles_3d, coning=settings.coning,
                factors=settings.coning_factors, cup_length=settings.cup_length,
                deflection=settings.tessellation)


#: seconds between looks for the handed-over parts
POLL = 0.02


def prepare_for_check(settings):
    """The ``prepare`` of the solids worker's :class:`~gearcad.solids.build.Handover`: a
    toothed part turned into the arrays of its tessellated tooth faces near +y
    (:func:`gearcad.checks.parts_check.part_mesh` at the check's deflection), so that this
    job needs no CAD kernel of its own."""
    def prepare(role, shape, analysis):
        from gearcad.checks.parts_check import part_bands, part_mesh

        return part_mesh(analysis.design, role, shape, part_bands(analysis)[role],
                         settings.tessellation).arrays()

    return prepare


def _handed_over(handover, need, say) -> dict:
    """The parts ``need`` from the files the solids worker writes into the handover folder
    (:func:`gearcad.solids.build.hand_over`): the tessellated tooth faces (``.npz``) where
    the handover prepares them, else the B-rep (``.brep``); waiting for them, a BuildError
    where the worker says they will not come."""
    from pathlib import Path

    from gearcad.core.errors import BuildError

    meshes = getattr(handover, "prepare", None) is not None
    folder = Path(getattr(handover, "folder", handover))
    t = time.perf_counter()
    out = {}
    for role in need:
        path = folder / f"{role}.{'npz' if meshes else 'brep'}"
        while not path.is_file():
            if (folder / "failed").is_file() or not folder.is_dir():
                raise BuildError("the mesh check of the built parts: the solids were not built")
            time.sleep(POLL)
        if meshes:
            from gearcad.checks.part_sections import LocalMesh

            with np.load(path) as arrays:
                out[role] = LocalMesh.from_arrays(arrays)
        else:
            from OCP.BinTools import BinTools
            from OCP.TopoDS import TopoDS_Shape

            shape = TopoDS_Shape()
            BinTools.Read_s(shape, str(path))
            out[role] = shape
    say(f"  check: took the {' and '.join(n.replace('_', ' ') for n in need)} as exported, "
        f"{time.perf_counter() - t:.2f} s")
    return out


def needs_kernel(built, fs_step, cs_step, handover) -> bool:
    """Whether the job needs the CAD kernel: to read a STEP or B-rep file, or to build."""
    if fs_step is not None or cs_step is not None:
        return True
    if built:
        return False
    return getattr(handover, "prepare", None) is None


def _solids(analysis, built, fs_step, cs_step, say, handover=None):
    from gearcad.checks.parts_input import parts_for_check

    built = dict(built or {})
    need = tuple(role for role, path in (("flexspline", fs_step), ("circular_spline", cs_step))
                 if path is None and role not in built)
    if need and handover is not None:
        built.update(_handed_over(handover, need, say))
        need = ()
    if need:
        from gearcad.solids.dims import part_dims
        from gearcad.solids.parts import build_parts

        t = time.perf_counter()
        built.update(build_parts(analysis, part_dims(analysis.design, analysis), None, need))
        say(f"  check: built the {' and '.join(n.replace('_', ' ') for n in need)} for the "
            f"mesh check, {time.perf_counter() - t:.2f} s")
    return parts_for_check(analysis, built, fs_step, cs_step)


def check_sections(analysis, fs, cs, pc):
    """The section polylines of the two parts (solids or their meshes) at the sections of
    the check ``pc`` (:func:`gearcad.checks.parts_check.part_sections`, the check's
    deflection)."""
    from gearcad.checks import part_sections as PS
    from gearcad.checks.parts_check import part_bands, part_sections

    bands = part_bands(analysis)
    return part_sections(analysis.design, fs, cs, bands["flexspline"],
                         bands["circular_spline"], len(pc.z),
                         max(pc.deflection.values()) if pc.deflection else PS.DEFLECTION)


def animation_frames(analysis, fs, cs, pc, frames: int = FRAMES, sec=None) -> dict:
    """The deformed section polylines of the teeth in mesh over one lobe period, per section
    of the check ``pc``: the CS window (spaces -1 .. 1, in the frame of space 0) and FS teeth
    :data:`ANIMATED_TEETH` placed by the section's deformation field (coning included), at
    ``frames`` positions of tooth 0 from -half a lobe period to +half a lobe period.
    ``sec``: the parts' sections (:func:`check_sections`) where already had."""
    from gearcad.checks.parts_check import FSField
    from gearcad.core.geometry2d import rotate

    d, prof = analysis.design, analysis.profile
    sec = sec if sec is not None else check_sections(analysis, fs, cs, pc)
    period = 2 * math.pi / d.lobes
    phi = np.linspace(-period / 2, period / 2, frames)
    out = {"phi": phi, "sections": list(pc.sections), "z": list(pc.z),
           "factors": list(pc.factors), "cs": [], "fs": []}
    for s in range(len(sec.z)):
        fld = FSField(d, prof, float(pc.factors[s]), sec.fs[s])
        teeth = []
        for k in ANIMATED_TEETH:
            placed = fld.place(phi + 2 * math.pi * k / d.z1)          # (frames, n, 2)
            # space k sits at 2 pi k / z2 in the CS frame (turned as the report's mesh plot)
            x, y = rotate(placed[..., 0], placed[..., 1], 2 * math.pi * k / d.z2)
            teeth.append(np.stack([x, y], -1).astype(np.float32))
        out["fs"].append(teeth)
        out["cs"].append(np.asarray(sec.cs[s], np.float32))
    return out


def run_job(analysis, settings, built=None, fs_step=None, cs_step=None, say=None,
            animate: bool = True, handover=None) -> dict:
    """The job itself: ``{"check": PartsCheck, "frames": dict or None, "assembly": dict or
    None, "seconds": s}`` (``frames``: :func:`animation_frames`; ``assembly``: the assembly
    as it runs, :func:`gearcad.checks.assembly_motion.motion`; both with ``animate``)."""
    from gearcad.checks.parts_check import check_parts, part_bands, part_mesh

    say = say or (lambda *_: None)
    t0 = time.perf_counter()
    fs, cs, sources = _solids(analysis, built, fs_step, cs_step, say, handover)
    # tessellated once, for the check and the animation's sections
    bands = part_bands(analysis)
    fs, cs = (part_mesh(analysis.design, role, part, bands[role], settings.tessellation)
              for role, part in (("flexspline", fs), ("circular_spline", cs)))
    t1 = time.perf_counter()
    pc = check_parts(analysis, fs, cs, sources=sources, **check_kwargs(settings))
    t2 = time.perf_counter()
    frames = assembly = None
    if animate:
        from gearcad.checks import assembly_motion

        sec = check_sections(analysis, fs, cs, pc)
        frames = animation_frames(analysis, fs, cs, pc, sec=sec)
        assembly = assembly_motion.motion(analysis, sec, pc)
    t3 = time.perf_counter()
    return {"check": pc, "frames": frames, "assembly": assembly,
            "seconds": {"parts": t1 - t0, "mesh_check": t2 - t1, "frames": t3 - t2,
                        "total": t3 - t0}}


class _InCaller:
    """No fork: the job runs in the caller when its result is asked for."""

    def __init__(self, settings, built, fs_step, cs_step, animate, handover=None):
        self._args = (settings, built, fs_step, cs_step, animate)
        self._handover = handover
        self._analysis = None

    def send_analysis(self, analysis):
        if self._analysis is None:
            self._analysis = analysis

    def watch(self, peer) -> None:
        pass                                       # the parts are there when it is asked

    def result(self, say=None) -> dict:
        settings, built, fs_step, cs_step, animate = self._args
        return run_job(self._analysis, settings, built, fs_step, cs_step, say, animate,
                       self._handover)

    def close(self):
        pass


class PartsJob:
    """The job in a forked process; :meth:`result` waits for it."""

    def __init__(self, process, conn):
        self._process = process
        self._conn = conn
        self._peer = None
        self._sent = False

    def send_analysis(self, analysis) -> None:
        """Send the analysis to the job, once: the job reads one, and a second message would
        fill the pipe while the job sends its result back (both ends then wait for ever)."""
        if not self._sent:
            self._sent = True
            self._conn.send(analysis)

    def watch(self, peer) -> None:
        """The solids worker that hands the parts over (``peer.failed()``,
        ``peer.result()``): should it end without them, :meth:`result` stops the job and
        raises the worker's error instead of waiting."""
        self._peer = peer

    def result(self, say=None) -> dict:
        from gearcad.core.errors import BuildError

        while self._peer is not None and not self._conn.poll(0.1):
            if self._peer.failed():
                self.close()
                self._peer.result()                    # raises the worker's error
                raise BuildError("the solids worker ended without the parts")
        try:
            kind, lines, payload = self._conn.recv()
        except (EOFError, OSError):
            self._process.join()
            raise BuildError(f"the mesh check of the built parts ended without a result "
                             f"(exit code {self._process.exitcode})") from None
        self._process.join()
        for line in lines:
            (say or (lambda *_: None))(line)
        if kind == "error":
            if self._peer is not None:
                # the parts did not come: the worker's own error says why
                end = time.monotonic() + 5.0
                while time.monotonic() < end and not self._peer.failed():
                    time.sleep(POLL)
                if self._peer.failed():
                    self._peer.result()
            raise payload
        return payload

    def close(self) -> None:
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._conn.close()


def _child(conn, settings, built, fs_step, cs_step, animate, handover=None):
    import signal

    from gearcad.core.errors import BuildError, DesignError, one_line

    signal.signal(signal.SIGTERM, lambda *_: os._exit(143))
    lines = []
    try:
        if needs_kernel(built, fs_step, cs_step, handover):
            from gearcad.solids.build import load_kernel

            load_kernel()                          # while the caller analyses
        analysis = conn.recv()
        out = run_job(analysis, settings, built, fs_step, cs_step, lines.append, animate,
                      handover)
        conn.send(("ok", lines, out))
    except EOFError:
        pass                                       # the caller ended before the analysis
    except (DesignError, BuildError) as exc:
        conn.send(("error", lines, exc))
    except BaseException as exc:  # noqa: BLE001 - reported to the caller as one line
        conn.send(("error", lines, BuildError(f"the mesh check of the built parts failed "
                                              f"({one_line(exc)})")))
    finally:
        conn.close()


def start(settings, built=None, fs_step=None, cs_step=None, animate: bool = True,
          parallel: bool = True, handover=None):
    """Start the job; returns an object with ``send_analysis(a)`` (to be called once),
    ``result(say)`` (waits; raises the job's one-line DesignError or BuildError),
    ``watch(worker)`` (the solids worker that hands the parts over into ``handover``) and
    ``close()``."""
    from gearcad.solids.build import can_fork

    if not parallel or not can_fork():
        return _InCaller(settings, built, fs_step, cs_step, animate, handover)
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=True)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    # not a daemon, so that a daemon caller's own children may start it too; close() stops it
    proc = ctx.Process(target=_child, args=(child, settings, built, fs_step, cs_step, animate,
                                            handover))
    proc.start()
    child.close()
    return PartsJob(proc, parent)
