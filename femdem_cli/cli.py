"""The ``femdem`` command: a thin Typer layer that parses, loads the config and calls a runner.

Every subcommand lives in ``femdem_cli/commands/<name>.py``. Exit codes: 0 done, 1 the run
failed or stopped early (its result file is valid and says why), 2 bad usage, config or input.
"""

from __future__ import annotations

import importlib
import sys

import typer

try:  # recent Typer vendors its own Click; its exceptions are not click's
    from typer._click import exceptions as cx
except ImportError:  # pragma: no cover - Typer on the installed Click
    from click import exceptions as cx

from femdem_cli.commands.common import app, err_console

COMMANDS = ("generate_revs", "select", "show_config", "demo", "bench", "dem_biaxial",
            "fem_biaxial", "sweep", "plot")

for _name in COMMANDS:
    importlib.import_module(f"femdem_cli.commands.{_name}")


def main() -> None:
    """The ``femdem`` entry point: a usage error is one line too (Click draws a box of several
    lines by default), then exit 2; --help and no arguments still print the help."""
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
    except typer.Abort:  # Ctrl-C at a prompt or before a command started
        err_console.print("interrupted", markup=False)
        code = 130
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
