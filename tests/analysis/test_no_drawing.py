"""analysis/ measures and plots/ draws: analysis reaches no plotting and no physics package
(it reads results through io/), and importing every analysis module loads no matplotlib."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.coupling.test_boundaries import PKG, offenders

ROOT = Path(__file__).resolve().parents[2]


def test_analysis_reaches_neither_plots_nor_the_physics():
    assert offenders("analysis", {"plots", "dem", "fem", "coupling", "experiments",
                                  "commands"}) == []


def test_measuring_loads_no_matplotlib():
    modules = sorted(p.stem for p in (PKG / "analysis").glob("*.py") if p.stem != "__init__")
    assert {"bands", "costs", "runs"} <= set(modules)       # the glob found the package
    code = ("import sys\n" + "".join(f"import femdem_cli.analysis.{m}\n" for m in modules)
            + "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
