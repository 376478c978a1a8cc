"""How far a family is: a live bar on a terminal (rich), plain lines otherwise.

The live view shows members done, running and failed, elapsed time and ETA, and the current
stage of each running member (read from the member's own progress lines). Without a terminal
(a log file, CI) every member that starts or finishes prints one line.
"""

from __future__ import annotations

import sys
import threading
import time


class PlainProgress:
    """One line per member finished (and per member started), for logs and pipes."""

    def __init__(self, total: int, stream=None):
        self.total = total
        self.stream = stream or sys.stdout
        self.done = 0
        self.failed = 0
        self.lock = threading.Lock()
        self.t0 = time.perf_counter()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def say(self, text: str) -> None:
        with self.lock:
            print(text, file=self.stream, flush=True)

    def stage(self, name: str, stage: str) -> None:
        if stage == "starting":
            self.say(f"  start {name}")

    def finished(self, row: dict, failed: bool) -> None:
        with self.lock:
            self.done += 1
            self.failed += failed
            k = self.done
        extra = f": {row['message']}" if row.get("message") else ""
        verdict = f" ({row['verdict']})" if row.get("verdict") else ""
        warn = f", {row['warnings']} warning(s)" if row.get("warnings") else ""
        t = row.get("wall_time_s")
        self.say(f"  [{k}/{self.total}] {row['name']}: {row['status']}{verdict}{warn}"
                 + (f" in {t:.1f} s" if t is not None else "") + extra)


class LiveProgress(PlainProgress):
    """A rich live display: the bar and a table of the running members and their stages."""

    def __init__(self, total: int, stream=None):
        super().__init__(total, stream)
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)

        self.console = Console(file=self.stream)
        self.running: dict[str, tuple[str, float]] = {}
        self.bar = Progress(TextColumn("[bold]members"), BarColumn(), MofNCompleteColumn(),
                            TextColumn("{task.fields[state]}"), TextColumn("elapsed"),
                            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                            console=self.console, auto_refresh=False)
        self.task = self.bar.add_task("family", total=total, state="")
        self.live = None

    def _render(self):
        from rich.console import Group
        from rich.table import Table

        with self.lock:
            self.bar.update(self.task, state=f"running {len(self.running)}, "
                                             f"failed {self.failed}")
            if not self.running:
                return Group(self.bar)
            table = Table(show_header=True, header_style="dim", box=None, pad_edge=False)
            table.add_column("running member")
            table.add_column("stage")
            table.add_column("s", justify="right")
            now = time.perf_counter()
            for name, (stage, t) in sorted(self.running.items(), key=lambda kv: kv[1][1]):
                table.add_row(name, stage, f"{now - t:.0f}")
        return Group(self.bar, table)

    def __enter__(self):
        from rich.live import Live

        outer = self

        class _View:
            def __rich__(self):
                return outer._render()

        self.live = Live(_View(), console=self.console, refresh_per_second=4, transient=False)
        self.live.__enter__()
        return self

    def __exit__(self, *exc):
        if self.live is not None:
            self.live.__exit__(*exc)
        return False

    def say(self, text: str) -> None:
        self.console.print(text, markup=False, highlight=False)

    def stage(self, name: str, stage: str) -> None:
        with self.lock:
            t = self.running.get(name, (None, time.perf_counter()))[1]
            self.running[name] = (stage, t)

    def finished(self, row: dict, failed: bool) -> None:
        with self.lock:
            self.running.pop(row["name"], None)
        super().finished(row, failed)
        self.bar.update(self.task, completed=self.done)


def make_progress(total: int, live: bool | None = None):
    """A live bar when stdout is a terminal (and rich is installed), plain lines otherwise."""
    if live is None:
        live = sys.stdout.isatty()
    if live:
        try:
            return LiveProgress(total)
        except ImportError:
            pass
    return PlainProgress(total)
