"""Package boundaries: dem/ and fem/ never import each other, plots/ imports neither;
coupling/ is the one place that knows both."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "femdem_cli"


def imported_packages(folder: str) -> dict[str, set[str]]:
    """{file: femdem_cli subpackages it imports} for every module under femdem_cli/<folder>."""
    out = {}
    for path in (PKG / folder).rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                mods = [node.module]
            else:
                continue
            for m in mods:
                parts = m.split(".")
                if parts[0] == "femdem_cli" and len(parts) > 1:
                    names.add(parts[1])
        out[str(path.relative_to(PKG))] = names
    return out


def offenders(folder: str, forbidden: set[str]) -> list[str]:
    return [f"{f} imports {sorted(n & forbidden)}"
            for f, n in imported_packages(folder).items() if n & forbidden]


def test_dem_does_not_import_fem_or_coupling():
    assert offenders("dem", {"fem", "coupling", "plots", "experiments", "commands"}) == []


def test_fem_does_not_import_dem_or_coupling():
    assert offenders("fem", {"dem", "coupling", "plots", "experiments", "commands"}) == []


def test_plots_import_neither_physics_package():
    assert offenders("plots", {"dem", "fem", "coupling", "experiments", "commands"}) == []


def test_coupling_knows_both_and_is_below_the_runners():
    got = set().union(*imported_packages("coupling").values())
    assert {"dem", "fem"} <= got
    assert not got & {"experiments", "commands", "plots", "config"}


def test_the_walker_sees_an_import(tmp_path, monkeypatch):
    # the check itself can fail: a module importing fem from dem is reported
    fake = tmp_path / "femdem_cli"
    (fake / "dem").mkdir(parents=True)
    (fake / "dem" / "bad.py").write_text("from femdem_cli.fem.newton import solve_step\n")
    monkeypatch.setattr(sys.modules[__name__], "PKG", fake)
    assert offenders("dem", {"fem"}) == ["dem/bad.py imports ['fem']"]
