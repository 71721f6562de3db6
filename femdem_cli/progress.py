"""Progress reporting for long loops: a rich bar on a terminal, one plain line per step otherwise.

Runners take a ``Reporter`` (default: silent) so they stay callable from Python and tests.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn


class Reporter:
    """Reports progress on stderr. ``quiet`` silences everything but :meth:`summary`."""

    def __init__(self, quiet: bool = False, verbose: bool = False, enabled: bool = True,
                 tty: bool | None = None):
        self.quiet = quiet or not enabled
        self.verbose = verbose and not self.quiet
        self.enabled = enabled
        self.console = Console(stderr=True, highlight=False)
        # a bar only on an interactive terminal: CI and batch logs get one line per step
        self.tty = (sys.stderr.isatty() and "CI" not in os.environ) if tty is None else tty

    def log(self, msg: str) -> None:
        if not self.quiet:
            self.console.print(msg, soft_wrap=True)

    def warn(self, msg: str) -> None:
        """A warning: shown even when quiet (it says the config asks for work it cannot use)."""
        if self.enabled:
            self.console.print(f"[yellow]warning:[/] {escape(msg)}", soft_wrap=True)

    def debug(self, msg: str) -> None:
        if self.verbose:
            self.console.print(f"[dim]{msg}[/]", soft_wrap=True)

    def summary(self, msg: str) -> None:
        """Final result lines go to stdout, even when quiet."""
        if self.enabled:
            print(msg)

    @contextlib.contextmanager
    def task(self, description: str, total: int | None):
        """Yield ``advance(n=1, info="")``; draws a bar on a terminal, else logs each advance."""
        if self.quiet:
            yield lambda n=1, info="": None
            return
        if self.tty:
            with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                          TimeElapsedColumn(), TextColumn("{task.fields[info]}"),
                          console=self.console, transient=False) as prog:
                tid = prog.add_task(description, total=total, info="")
                yield lambda n=1, info="": prog.update(tid, advance=n, info=info)
            return
        t0 = time.perf_counter()
        done = [0]

        def advance(n=1, info=""):
            done[0] += n
            tot = f"/{total}" if total else ""
            self.console.print(f"{description}: {done[0]}{tot} ({time.perf_counter() - t0:.1f} s) {info}",
                               soft_wrap=True)

        yield advance


SILENT = Reporter(enabled=False)
