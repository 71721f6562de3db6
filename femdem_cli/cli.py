"""The ``femdem`` command: a thin Typer layer that parses, loads the config and calls a runner.

Every subcommand lives in ``femdem_cli/commands/<name>.py``. Exit codes: 0 done, 1 the run
failed or stopped early (its result file is valid and says why), 2 bad usage, config or input,
130 / 143 stopped by SIGINT / SIGTERM (at any moment: the handlers are installed before the
second of imports below, and a signal after the command's end is reported too).
"""

from __future__ import annotations

import sys

# a spawned worker process imports this module too (as its parent's __main__): its signals
# are its parent's business (parallel/process_pool.worker_init)
try:  # the handlers' own imports (socket, threading: milliseconds): a signal in them, before
    # any handler is installed, is one line too (nothing has been written yet)
    from femdem_cli import interrupts

    if "--multiprocessing-fork" not in sys.argv:
        interrupts.install()
except KeyboardInterrupt as _exc:
    if "--multiprocessing-fork" in sys.argv:
        raise
    import os
    import signal

    for _s in (signal.SIGINT, signal.SIGTERM):   # the rest of a storm: no second traceback
        signal.signal(_s, signal.SIG_IGN)
    print("interrupted", file=sys.stderr, flush=True)
    os._exit(143 if type(_exc).__name__ == "Terminated" else 130)

COMMANDS = ("generate_revs", "select", "show_config", "demo", "bench", "dem_biaxial",
            "fem_biaxial", "sweep", "plot")


def _stopped(signum: int | None = None) -> int:
    """Say ``interrupted`` (one line) and return the exit code of the signal that stops us."""
    interrupts.absorb()
    signum = signum or interrupts.stopped_by() or 2
    print("interrupted", file=sys.stderr, flush=True)
    return 128 + signum


try:  # a second of imports: a signal here is one line, not a traceback
    import importlib

    import typer

    try:  # recent Typer vendors its own Click; its exceptions are not click's
        from typer._click import exceptions as cx
    except ImportError:  # pragma: no cover - Typer on the installed Click
        from click import exceptions as cx

    from femdem_cli.commands.common import app, err_console

    for _name in COMMANDS:
        importlib.import_module(f"femdem_cli.commands.{_name}")
except KeyboardInterrupt:
    if "--multiprocessing-fork" in sys.argv:  # a worker: its parent says it
        raise
    code = _stopped()
    interrupts.leave()
    raise SystemExit(code) from None


def main() -> None:
    """The ``femdem`` entry point: a usage error is one line too (Click draws a box of several
    lines by default), then exit 2; --help and no arguments still print the help."""
    try:
        code = _run()
    except KeyboardInterrupt:  # between the command's end and here
        code = _stopped()
    interrupts.absorb()  # from here on, a signal only changes the exit code (below)
    from femdem_cli.io import locks

    locks.release_all()  # a lock a signal kept from its owner's release (none on a clean end)
    late = interrupts.stopped_by()
    if late and code == 0:  # the command had finished: its result is complete
        print("interrupted (after the command had finished: its result is complete)",
              file=sys.stderr, flush=True)
        code = 128 + late
    _exit(code)


def _run() -> int:
    try:
        code = app(standalone_mode=False)
    except cx.NoArgsIsHelpError as exc:
        print(exc.ctx.get_help() if exc.ctx else str(exc))
        code = 0
    except cx.UsageError as exc:
        where = f"femdem {exc.ctx.info_name} --help" if exc.ctx and exc.ctx.parent else "femdem --help"
        err_console.print(f"error: {' '.join(exc.format_message().split())} (see {where})",
                          soft_wrap=True, markup=False, highlight=False)
        code = 2
    except (typer.Abort, KeyboardInterrupt):  # Ctrl-C at a prompt or before a command started
        code = _stopped()
    return code if isinstance(code, int) else 0


def _exit(code: int) -> None:
    """Exit with ``code``. After HDF5 failed a write to a file still open (a disk that filled
    under a batch run, ``io/disk.HDF5_BROKEN``), HDF5 crashes at interpreter exit: the line
    that says what happened is out, so leave without that clean-up."""
    from femdem_cli.io.disk import HDF5_BROKEN

    interrupts.leave()
    if HDF5_BROKEN:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    main()
