"""The solids of a design built and exported in a forked worker process, so that the caller can
run the meshing checks on the other core meanwhile.

The worker is a fork of the caller after the analysis: it inherits the analysis as it is (no
pickling, no second analysis) and runs :func:`gearcad.solids.build.build_all`, which writes the
files atomically as always. Its progress lines and its result (or its one-line error) come back
through a pipe; a thread of the caller hands the lines to the caller's ``progress`` as they
arrive. Where the platform cannot fork, :func:`start_build` builds in the caller instead and
the result is ready at once.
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


class _Done:
    """The build already ran in the caller (no fork on this platform)."""

    def __init__(self, outcome):
        self._outcome = outcome

    def result(self) -> dict:
        kind, payload = self._outcome
        if kind == "error":
            raise payload
        return payload

    def close(self):
        pass


def _stop(signum, frame):
    raise KeyboardInterrupt   # the build removes its temporary folder on the way out


def _child(conn, design, analysis, out_dir, formats):
    import signal

    from gearcad.core.errors import BuildError, DesignError
    from gearcad.solids.build import build_all

    signal.signal(signal.SIGTERM, _stop)

    try:
        written = build_all(design, analysis, out_dir, formats=formats,
                            progress=lambda m: conn.send(("say", m)))
        conn.send(("ok", written))
    except (DesignError, BuildError) as exc:
        conn.send(("error", exc))
    except BaseException as exc:  # noqa: BLE001 - reported to the caller as one line
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        conn.send(("error", BuildError(f"{design.name}: the solids failed ({msg})")))
    finally:
        conn.close()


def start_build(design, analysis, out_dir, formats, progress=print):
    """Start :func:`~gearcad.solids.build.build_all` in a forked worker; returns an object with
    ``result()`` (waits; the files written, or the build's error raised) and ``close()``."""
    if "fork" not in multiprocessing.get_all_start_methods() or sys.platform == "win32":
        from gearcad.solids.build import build_all

        try:
            return _Done(("ok", build_all(design, analysis, out_dir, formats=formats,
                                          progress=progress)))
        except Exception as exc:  # noqa: BLE001 - raised again by result()
            return _Done(("error", exc))
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    # not a daemon: the build shares its exports with a child of its own
    proc = ctx.Process(target=_child, args=(child, design, analysis, os.fspath(out_dir), formats))
    proc.start()
    child.close()
    return BuildWorker(proc, parent, progress)
