"""No import circle inside the package.

Every module of ``femdem_cli`` is parsed (not imported) and every ``import`` statement in it —
at module level, inside functions and under ``if TYPE_CHECKING`` alike — becomes an edge of
the module graph. A strongly connected component of more than one module is a circle: two
modules that each need the other, which only a lazy import or a lucky import order keeps
working, and which no reader can understand one without the other.

Edges: ``import a.b.c`` and ``from a.b.c import x`` point at ``a.b.c``, and ``from a.b import c``
at ``a.b.c`` when ``c`` is a submodule, else at ``a.b`` (``c`` is a name of ``a.b``); relative
imports are resolved against the importing module's package. Decision: the parent packages
that Python runs on the way (``a``, ``a.b`` for ``a.b.c``) are not edges. Counting them would
make every package ``__init__`` that imports its own submodules (``plots/__init__`` does) a
circle with each of them, though Python runs that ``__init__`` to its end before a submodule
asks it for anything; a submodule that does ask its package for a name (``from femdem_cli.plots
import load``) is an explicit edge to ``__init__`` and is caught. Dynamic imports
(``importlib.import_module`` of a computed name: the CLI's command table) are not seen.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "femdem_cli"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

# Circles known and left for their owner (each one named, with why it is not fixed here); the
# test fails on any other circle, and on an entry here that is no longer a circle.
ALLOWED: dict[frozenset[str], str] = {}


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path = ROOT) -> dict[str, Path]:
    return {module_name(p, root): p for p in sorted(root.rglob("*.py"))}


def _resolve(importer: str, is_package: bool, level: int, module: str | None) -> str:
    """The absolute name a relative ``from`` import refers to."""
    if level == 0:
        return module or ""
    base = importer.split(".")
    if not is_package:
        base = base[:-1]  # a module's imports are relative to its package
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The modules of ``known`` that the module ``name`` (file ``path``) imports."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    out: set[str] = set()

    def target(dotted: str) -> None:
        # the longest known prefix: ``import a.b.c`` where only ``a.b`` is ours counts as a.b
        parts = dotted.split(".")
        for k in range(len(parts), 0, -1):
            cand = ".".join(parts[:k])
            if cand in known:
                out.add(cand)
                return

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target(alias.name)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(name, is_package, node.level, node.module)
            for alias in node.names:
                sub = f"{base}.{alias.name}" if base else alias.name
                target(sub if sub in known else base)
    out.discard(name)
    return out


def graph(root: Path = ROOT) -> dict[str, set[str]]:
    mods = modules(root)
    known = set(mods)
    return {name: imports_of(name, path, known) for name, path in mods.items()}


def circles(g: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[frozenset[str]] = []
    counter = 0
    for start in sorted(g):
        if start in index:
            continue
        work = [(start, iter(sorted(g[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(g[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        found.append(frozenset(comp))
    return found


def test_the_package_has_no_import_circle():
    found = circles(graph())
    unexpected = [sorted(c) for c in found if c not in ALLOWED]
    assert not unexpected, f"import circles inside {PACKAGE}: {unexpected}"
    stale = [sorted(c) for c in ALLOWED if c not in found]
    assert not stale, f"allowed circles that are gone (remove them from ALLOWED): {stale}"


def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return root / PACKAGE


@pytest.mark.parametrize("files, expected", [
    # a lazy import inside a function closes the circle as much as one at the top
    ({"a.py": "import femdem_cli.b\n", "b.py": "def f():\n    from femdem_cli import a\n"},
     {"femdem_cli.a", "femdem_cli.b"}),
    # relative imports, ``from . import submodule`` and ``from .m import name``
    ({"p/__init__.py": "", "p/x.py": "from . import y\n", "p/y.py": "from .x import f\n"},
     {"femdem_cli.p.x", "femdem_cli.p.y"}),
    # ``from pkg import name`` defined in the package's __init__, which imports the submodule
    ({"q/__init__.py": "from femdem_cli.q.m import g\nname = 1\n",
      "q/m.py": "from femdem_cli.q import name\n"},
     {"femdem_cli.q", "femdem_cli.q.m"}),
])
def test_a_circle_is_found(tmp_path, files, expected):
    root = _write(tmp_path, {f"{PACKAGE}/__init__.py": "", **{f"{PACKAGE}/{k}": v
                                                                for k, v in files.items()}})
    assert circles(graph(root)) == [frozenset(expected)]


def test_a_package_importing_its_own_submodules_is_no_circle(tmp_path):
    # the decision in the module docstring: the parent package run on the way is no edge
    root = _write(tmp_path, {f"{PACKAGE}/__init__.py": "",
                             f"{PACKAGE}/p/__init__.py": "from femdem_cli.p.a import f\n",
                             f"{PACKAGE}/p/a.py": "from femdem_cli.p import b\n",
                             f"{PACKAGE}/p/b.py": "import os\n"})
    assert circles(graph(root)) == []
