"""The Typer app and what every subcommand shares: options, error handling, logging."""

from __future__ import annotations

import functools
import sys
import traceback
from pathlib import Path
from typing import Callable, List, Optional

import typer
from rich.console import Console
from rich.markup import escape

from femdem_cli import interrupts
from femdem_cli.errors import InputError, Interrupted, RunFailed, Terminated
from femdem_cli.io import outputs
from femdem_cli.io.disk import is_full

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Double-scale FEM x DEM simulation of granular materials.")
err_console = Console(stderr=True, highlight=False)

# Shared option declarations (Typer reads defaults from these).
OutOpt = typer.Option(None, "--out", "-o", help="Output file or folder.")
OverwriteOpt = typer.Option(False, "--overwrite", help="Replace an existing output (only once "
                            "the new one is complete).")
ResumeOpt = typer.Option(False, "--resume", help="Continue an interrupted run, skipping what is "
                         "already in its file.")
# str, not Path: Typer's Path would drop a trailing "/", which means "into this folder"
OutStrOpt = typer.Option(None, "--out", "-o", help="Output file, or folder when it ends with /.")
SetOpt = typer.Option(None, "--set", help="Override a config value: dotted.key=value (YAML value). Repeatable.")
WorkersOpt = typer.Option(None, "--workers", "-j", envvar="FEMDEM_WORKERS",
                          help="Worker processes (overrides executor.workers).")
SeedOpt = typer.Option(None, "--seed", help="Override the config seed.")
QuietOpt = typer.Option(False, "--quiet", "-q", help="Only errors and the final summary.")
VerboseOpt = typer.Option(False, "--verbose", "-v", help="More detail.")


def _line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())  # one line, whatever the message held
    return escape(text or type(exc).__name__)  # "[Errno 2]" is text, not rich markup


def _quiet_h5py_dealloc(hook):
    """sys.excepthook without the traceback h5py prints (through it) when it frees an object
    of a file HDF5 failed to write to (a full disk): the run's own error says what failed."""
    if getattr(hook, "quiet_h5py", False):
        return hook

    def quiet(kind, value, tb):
        if issubclass(kind, RuntimeError) and tb is not None and any(
                fr.filename.endswith("_objects.pyx") for fr in traceback.extract_tb(tb)):
            return
        hook(kind, value, tb)

    quiet.quiet_h5py = True
    return quiet


def guarded(fn: Callable) -> Callable:
    """Every way a command ends, as one line on stderr and an exit code.

    2: InputError (bad usage, config or input file). 1: RunFailed (the file records why), or
    the operating system failing a run under way (disk full, a vanished folder). 130 / 143:
    SIGINT / SIGTERM (what finished is kept; ``--resume`` continues). 3: anything else, a bug;
    its traceback only with ``-v``.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        verbose = bool(kwargs.get("verbose"))
        try:
            interrupts.install()   # raises a signal the start-up second recorded
            if not verbose:  # h5py reports failed closes of a broken file this way: not to a user
                sys.unraisablehook = lambda unraisable: None
                sys.excepthook = _quiet_h5py_dealloc(sys.excepthook)
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except InputError as exc:
            err_console.print(f"[bold red]error:[/] {_line(exc)}", soft_wrap=True)
            raise typer.Exit(2)
        except RunFailed as exc:
            err_console.print(f"[bold red]run failed:[/] {_line(exc)}", soft_wrap=True)
            raise typer.Exit(1)
        except Interrupted as exc:
            err_console.print(f"[bold red]interrupted:[/] {_line(exc)}", soft_wrap=True)
            raise typer.Exit(128 + exc.signum)
        except KeyboardInterrupt as exc:  # a runner that keeps no partial file, or before one
            code = 143 if isinstance(exc, Terminated) else 130
            err_console.print("[bold red]interrupted[/]")
            raise typer.Exit(code)
        except (OSError, MemoryError) as exc:
            if verbose:
                err_console.print(traceback.format_exc(), markup=False, highlight=False)
            what = "out of memory" if isinstance(exc, MemoryError) else _line(exc)
            err_console.print(f"[bold red]run failed:[/] {what}", soft_wrap=True)
            raise typer.Exit(1)
        except Exception as exc:
            if verbose:
                err_console.print(traceback.format_exc(), markup=False, highlight=False)
            if is_full(exc):  # HDF5's word for a full disk is a RuntimeError
                err_console.print(f"[bold red]run failed:[/] no space left on the disk: "
                                  f"{_line(exc)}", soft_wrap=True)
                raise typer.Exit(1)
            err_console.print(f"[bold red]internal error:[/] {type(exc).__name__}: {_line(exc)} "
                              "(a bug: please report it; -v shows the traceback)", soft_wrap=True)
            raise typer.Exit(3)
        finally:
            interrupts.ended()

    return wrapper


def resolve_out(out, default: str, inputs=()) -> Path:
    """``--out`` (None: ``default``); a trailing ``/`` is a folder that gets the default name.
    Declare ``out`` as ``Optional[str]``: Typer's Path drops the trailing slash. ``inputs``:
    files the command reads that its runner does not know of (the config), refused as the
    destination."""
    path = outputs.resolve_out(out, default)
    outputs.check_not_input(path, inputs)
    return path


def overrides(sets: Optional[List[str]], seed: Optional[int] = None,
              workers: Optional[int] = None, has_executor: bool = True) -> list[str]:
    """Fold --seed and --workers into the --set list so they are validated like the file."""
    items = list(sets or [])
    if seed is not None:
        items.append(f"seed={seed}")
    if workers is not None and has_executor:
        items.append(f"executor.workers={workers}")
    return items


MaxMemoryOpt = typer.Option(None, "--max-memory", help="Refuse a run whose memory estimate "
                             "exceeds this (e.g. 16G; default 80% of this machine's memory, "
                             "or FEMDEM_MAX_MEMORY).")


def preflight(cfg, max_memory: str | None = None, revs=None) -> None:
    """What a config asks of the machine, checked before any file is written (exit 2, one
    line): the memory the run will need (:func:`femdem_cli.config.limits.check`; ``revs``: a
    REV file given on the command line), and a dask executor's packages, cluster keywords and
    scheduler (:func:`femdem_cli.parallel.dask_client.check_executor`)."""
    from femdem_cli.config import limits
    from femdem_cli.parallel.dask_client import check_executor

    limits.check(cfg, max_memory, revs)
    ex = getattr(cfg, "executor", None)
    if ex is not None:
        check_executor(ex.kind, ex.address, ex.cluster)
