"""Package boundaries, through indirect imports too (a module imports what its imports import):
dem/ and fem/ never reach each other; io/ and plots/ reach at most one of them; coupling/ (and
the runners above it) is the one place that knows both."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[2] / "femdem_cli"
RUNNERS = {"experiments", "commands", "cli", "__main__"}   # above coupling: they may know all


def _modules() -> dict[str, Path]:
    out = {}
    for path in PKG.rglob("*.py"):
        parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """{module: femdem_cli modules it imports}, anywhere in its text (imports inside functions
    included); importing a.b.c imports the packages a.b and a too."""
    mods = _modules()

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for m, path in mods.items():
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            for n in names:
                r = resolve(n) if n.split(".")[0] == "femdem_cli" else None
                while r:
                    out.add(r)
                    r = r.rpartition(".")[0] if "." in r else None
        graph[m] = out - {m}
    return graph


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def reached_packages() -> dict[str, set[str]]:
    """{module (relative path): the femdem_cli subpackages it reaches, directly or not}."""
    graph = import_graph()
    out = {}
    for m in graph:
        seen, todo = set(), [m]
        while todo:
            for y in graph[todo.pop()]:
                if y not in seen:
                    seen.add(y)
                    todo.append(y)
        out[m] = {_package(y) for y in seen} - {"", _package(m)}
    return out


def offenders(folder: str, forbidden: set[str]) -> list[str]:
    return [f"{m} reaches {sorted(n & forbidden)}" for m, n in sorted(reached_packages().items())
            if _package(m) == folder and n & forbidden]


def test_dem_does_not_reach_fem_or_coupling():
    assert offenders("dem", {"fem", "coupling", "plots", "experiments", "commands", "io"}) == []


def test_fem_does_not_reach_dem_or_coupling():
    assert offenders("fem", {"dem", "coupling", "plots", "experiments", "commands", "io"}) == []


def test_io_and_plots_stay_below_coupling():
    for folder in ("io", "plots"):
        assert offenders(folder, {"coupling", "experiments", "commands"}) == []
    assert offenders("plots", {"fem"}) == []   # fem files are read through io, not fem/


def test_only_coupling_and_the_runners_know_both_physics_packages():
    both = sorted(m for m, n in reached_packages().items()
                  if {"dem", "fem"} <= n | {_package(m)}
                  and _package(m) not in RUNNERS | {"coupling"})
    assert both == []


def test_coupling_knows_both_and_is_below_the_runners():
    reached = reached_packages()
    got = set().union(*(n for m, n in reached.items() if _package(m) == "coupling"))
    assert {"dem", "fem"} <= got
    assert not got & {"experiments", "commands", "plots", "config"}


def test_the_walker_sees_an_indirect_import(tmp_path, monkeypatch):
    # the check itself can fail: dem reaching fem through an io module is reported, and an
    # io module that reaches both is named
    fake = tmp_path / "femdem_cli"
    for sub in ("dem", "fem", "io"):
        (fake / sub).mkdir(parents=True)
        (fake / sub / "__init__.py").write_text("")
    (fake / "__init__.py").write_text("")
    (fake / "fem" / "newton.py").write_text("x = 1\n")
    (fake / "dem" / "state.py").write_text("y = 2\n")
    (fake / "io" / "mesh_file.py").write_text("from femdem_cli.fem.newton import x\n")
    (fake / "io" / "both.py").write_text("import femdem_cli.io.mesh_file\n"
                                         "def f():\n    from femdem_cli.dem import state\n")
    (fake / "dem" / "bad.py").write_text("from femdem_cli.io import mesh_file\n")
    monkeypatch.setattr(sys.modules[__name__], "PKG", fake)
    assert offenders("dem", {"fem"}) == ["femdem_cli.dem.bad reaches ['fem']"]
    assert reached_packages()["femdem_cli.io.both"] == {"dem", "fem"}
    assert offenders("io", {"dem"}) == ["femdem_cli.io.both reaches ['dem']"]
