"""The ``femdem`` command: a thin Typer layer that parses, loads the config and calls a runner.

Every subcommand lives in ``femdem_cli/commands/<name>.py``. Exit codes: 0 done, 1 the run
failed or stopped early (its result file is valid and says why), 2 bad usage, config or input.
"""

from __future__ import annotations

import importlib
import sys

from femdem_cli.commands.common import app

COMMANDS = ("generate_revs", "select", "show_config", "demo", "bench", "dem_biaxial",
            "fem_biaxial", "plot")

for _name in COMMANDS:
    try:
        importlib.import_module(f"femdem_cli.commands.{_name}")
    except ModuleNotFoundError as exc:  # a subcommand still being built
        if exc.name != f"femdem_cli.commands.{_name}":
            raise


def main() -> None:
    try:
        app(standalone_mode=True)
    except SystemExit as exc:
        # click reports usage errors with code 2 already; keep every other code as is
        sys.exit(exc.code)


if __name__ == "__main__":
    main()
