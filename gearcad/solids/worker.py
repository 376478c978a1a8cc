"""The solids of a design built and exported in a forked worker process, so that the caller can
run the analysis and the meshing checks on the other core meanwhile.

The worker is a fork of the caller. Started before the analysis (:func:`start_build` with no
analysis), it imports the CAD kernel, which takes about as long as the analysis, while the
caller analyses; :meth:`BuildWorker.send_analysis` then hands it the analysis (pickled, a few
hundred kilobytes). Started after it, the worker inherits the analysis as it is. Either way it
runs :func:`gearcad.solids.build.build_all`, which writes the files atomically as always. Its
progress lines and its result (or its one-line error) come back through a pipe; a thread of the
caller hands the lines to the caller's ``progress`` as they arrive. Where the platform cannot
fork, :func:`start_build` builds in the caller instead (at once, or when the analysis is sent).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading


class BuildWorker:
    """A build running beside the caller; :meth:`result` waits for it."""

    def __init__(self, process, conn, progress):
        self._process = process
        self._conn = conn
        self._progress = progress
        self._outcome = None
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        try:
            while True:
                kind, payload = self._conn.recv()
                if kind == "say":
                    if self._progress:
                        self._progress(payload)
                else:
                    self._outcome = (kind, payload)
                    return
        except (EOFError, OSError):
            return

    def send_analysis(self, analysis) -> None:
        """Hand the analysis to a worker started without one (it waits for it)."""
        self._conn.send(("analysis", analysis))

    def failed(self) -> bool:
        """Whether the worker has ended without delivering its files (an error, or killed);
        :meth:`result` then raises why."""
        return not self._reader.is_alive() and (self._outcome is None
                                                or self._outcome[0] == "error")

    def result(self) -> dict:
        """The files written ({kind: Path}); raises the build's DesignError or BuildError."""
        from gearcad.core.errors import BuildError

        self._reader.join()
        self._process.join()
        if self._outcome is None:
            raise BuildError(f"the solids worker ended without a result "
                             f"(exit code {self._process.exitcode})")
        kind, payload = self._outcome
        if kind == "error":
            raise payload
        return payload

    def close(self):
        """Stop the worker if it still runs (the caller failed or was interrupted)."""
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._conn.close()


class _InCaller:
    """No fork on this platform: the build runs in the caller, at once or when the analysis
    is sent."""

    def __init__(self, design, out_dir, formats, progress, kwargs):
        self._args = (design, out_dir, formats, progress, kwargs)
        self._outcome = None

    def send_analysis(self, analysis) -> None:
        from gearcad.solids.build import build_all

        design, out_dir, formats, progress, kwargs = self._args
        try:
            self._outcome = ("ok", build_all(design, analysis, out_dir, formats=formats,
                                             progress=progress, **kwargs))
        except Exception as exc:  # noqa: BLE001 - raised again by result()
            self._outcome = ("error", exc)

    def failed(self) -> bool:
        return self._outcome is not None and self._outcome[0] == "error"

    def result(self) -> dict:
        kind, payload = self._outcome
        if kind == "error":
            raise payload
        return payload

    def close(self):
        pass


def _stop(signum, frame):
    raise KeyboardInterrupt   # the build removes its temporary folder on the way out


def _child(conn, design, analysis, out_dir, formats, kwargs):
    import signal

    from gearcad.core.errors import BuildError, DesignError

    signal.signal(signal.SIGTERM, _stop)
    from gearcad.solids.build import hand_over_failed

    try:
        from gearcad.solids.build import build_all, load_kernel

        if analysis is None:
            load_kernel()                       # while the caller analyses
            kind, analysis = conn.recv()
        written = build_all(design, analysis, out_dir, formats=formats,
                            progress=lambda m: conn.send(("say", m)), **kwargs)
        conn.send(("ok", written))
    except EOFError:
        pass                                    # the caller ended before the analysis
    except (DesignError, BuildError) as exc:
        hand_over_failed(kwargs.get("handover"), str(exc))
        conn.send(("error", exc))
    except BaseException as exc:  # noqa: BLE001 - reported to the caller as one line
        from gearcad.core.errors import one_line

        hand_over_failed(kwargs.get("handover"), str(exc))
        conn.send(("error", BuildError(f"{design.name}: the solids failed ({one_line(exc)})")))
    finally:
        conn.close()


def start_build(design, analysis, out_dir, formats, progress=print, **kwargs):
    """Start :func:`~gearcad.solids.build.build_all` in a forked worker; returns an object with
    ``result()`` (waits; the files written, or the build's error raised), ``close()`` and, for
    ``analysis=None`` (the worker loads the CAD kernel and waits), ``send_analysis(a)``.
    ``kwargs`` go to ``build_all`` (``stl_tolerance``; ``handover``: the folder where the
    toothed parts' B-reps are handed to the mesh check of the built parts)."""
    from gearcad.solids.build import can_fork

    if not can_fork():
        job = _InCaller(design, out_dir, formats, progress, kwargs)
        if analysis is not None:
            job.send_analysis(analysis)
        return job
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=True)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    # not a daemon: the build shares its exports with a child of its own
    proc = ctx.Process(target=_child, args=(child, design, analysis, os.fspath(out_dir), formats,
                                            kwargs))
    proc.start()
    child.close()
    return BuildWorker(proc, parent, progress)
