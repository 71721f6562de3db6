"""The ``femdem`` command: a thin Typer layer that parses, loads the config and calls a runner.

Every subcommand lives in ``femdem_cli/commands/<name>.py``. Exit codes: 0 done, 1 the run
failed or stopped early (its result file is valid and says why), 2 bad usage, config or input.
"""

from __future__ import annotations

import importlib

from femdem_cli.commands.common import app

COMMANDS = ("generate_revs", "select", "show_config", "demo", "bench", "dem_biaxial",
            "fem_biaxial", "plot")

for _name in COMMANDS:
    importlib.import_module(f"femdem_cli.commands.{_name}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
