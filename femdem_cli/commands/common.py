"""The Typer app and what every subcommand shares: options, error handling, logging."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Callable, List, Optional

import typer
from rich.console import Console

from femdem_cli.errors import InputError, RunFailed

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Double-scale FEM x DEM simulation of granular materials.")
err_console = Console(stderr=True, highlight=False)

# Shared option declarations (Typer reads defaults from these).
OutOpt = typer.Option(None, "--out", "-o", help="Output file or folder.")
OverwriteOpt = typer.Option(False, "--overwrite", help="Replace an existing output.")
SetOpt = typer.Option(None, "--set", help="Override a config value: dotted.key=value (YAML value). Repeatable.")
WorkersOpt = typer.Option(None, "--workers", "-j", envvar="FEMDEM_WORKERS",
                          help="Worker processes (overrides executor.workers).")
SeedOpt = typer.Option(None, "--seed", help="Override the config seed.")
QuietOpt = typer.Option(False, "--quiet", "-q", help="Only errors and the final summary.")
VerboseOpt = typer.Option(False, "--verbose", "-v", help="More detail.")


def guarded(fn: Callable) -> Callable:
    """Turn InputError into exit 2 and RunFailed into exit 1, each with one line on stderr."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            err_console.print(f"[bold red]error:[/] {exc}", soft_wrap=True)
            raise typer.Exit(2)
        except RunFailed as exc:
            err_console.print(f"[bold red]run failed:[/] {exc}", soft_wrap=True)
            raise typer.Exit(1)
        except KeyboardInterrupt:
            err_console.print("[bold red]interrupted[/]")
            raise typer.Exit(130)

    return wrapper


def resolve_out(out: Optional[Path], default: str) -> Path:
    return Path(out) if out is not None else Path(default)


def overrides(sets: Optional[List[str]], seed: Optional[int] = None,
              workers: Optional[int] = None, has_executor: bool = True) -> list[str]:
    """Fold --seed and --workers into the --set list so they are validated like the file."""
    items = list(sets or [])
    if seed is not None:
        items.append(f"seed={seed}")
    if workers is not None and has_executor:
        items.append(f"executor.workers={workers}")
    return items
