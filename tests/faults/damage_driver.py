"""Run femdem commands in-process on damaged files, one JSON line per case (a child process of
the damaged-file test, so that a crash of the HDF5 library inside a reader is seen, not fatal).

argv[1]: a JSON file with a list of {"args": [...], "file": path}. For each case it prints
{"i", "code", "out", "same"} where ``same`` says whether the damaged file still reads back
identical to its original (damage in unused bytes), computed with h5py in this process.
"""

from __future__ import annotations

import json
import sys

from typer.testing import CliRunner

import femdem_cli.cli  # noqa: F401
from femdem_cli.commands.common import app
from tests.faults.helpers import dump


def same(damaged: str, original: str) -> bool:
    try:
        return dump(damaged) == dump(original)
    except Exception:
        return False


def main() -> None:
    cases = json.load(open(sys.argv[1]))
    runner = CliRunner()
    for i, c in enumerate(cases):
        print(json.dumps({"i": i, "start": True}), flush=True)
        r = runner.invoke(app, c["args"])
        out = r.output
        if r.exception is not None and not isinstance(r.exception, SystemExit):
            out += f"\nUNCAUGHT {type(r.exception).__name__}: {r.exception}"
        print(json.dumps({"i": i, "code": r.exit_code, "out": out,
                          "same": same(c["file"], c["original"])}), flush=True)


if __name__ == "__main__":
    main()
