"""Every command compiles the DEM kernels with femdem's code-generation settings
(``dem/codegen.configure_cpu_features``), whatever it imports first.

numba fixes its CPU features when its code generator is created, which the first ``@njit``
declaration of a process does; ``fem/explicit_kernels.py`` declares kernels too. A command that
imported it before ``femdem_cli.dem`` (fem-biaxial and sweep did) ran every DEM kernel compiled
for other settings: bitwise the same numbers, but cached apart, so the first fem-biaxial after
generate-revs compiled the whole DEM engine again (about 50 s of CPU, measured, in every cold
test run and for every user). Each case runs a command in a fresh interpreter and reads the
features its code generator got.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ELASTIC = ROOT / "configs/smoke/fe_elastic.yaml"   # no DEM: the imports are what is tested

CHILD = """
import sys
from femdem_cli.cli import main
sys.argv = ["femdem", *sys.argv[1:]]
try:
    main()
except SystemExit as exc:
    code = exc.code
from numba.core.registry import cpu_target
print(code, "-prefer-256-bit" in cpu_target.target_context.codegen()._tm_features)
"""


def _wanted() -> bool:
    """Whether femdem's settings lift LLVM's 256-bit preference on this host."""
    from femdem_cli.dem.codegen import host_features

    return ("+avx512f" in host_features() and not os.environ.get("NUMBA_CPU_FEATURES")
            and os.environ.get("FEMDEM_VECTOR_WIDTH") != "256")


def _sweep(tmp_path) -> Path:
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump({"name": "s", "experiment": "fem-biaxial", "base": str(ELASTIC),
                                 "grid": {"loading.max_axial_strain": [0.001]},
                                 "reference": {"name": "ref", "set": {}}}))
    return p


@pytest.mark.parametrize("command", ["fem-biaxial", "sweep"])
def test_a_command_compiles_with_femdem_settings(tmp_path, command):
    args = (["fem-biaxial", ELASTIC, "--set", "loading.max_axial_strain=0.001"]
            if command == "fem-biaxial" else ["sweep", _sweep(tmp_path)])
    r = subprocess.run([sys.executable, "-c", CHILD, *map(str, args), "--out",
                        str(tmp_path / "o.h5"), "-q"], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    code, lifted = r.stdout.split()[-2:]
    assert code in ("0", "None"), r.stderr
    assert lifted == str(_wanted()), r.stderr
