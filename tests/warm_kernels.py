"""The session's smoke REVs, and numba's kernels compiled once for a parallel test run.

With a cold numba cache, compiling the DEM engine takes about a minute of one core, and every
test worker that reached a kernel before it was cached compiled it again (measured: 120 s more
CPU in two workers than in one for tests/coupling and tests/dem). On a pytest-xdist run,
``tests/conftest.py`` starts this module once, beside the workers, as soon as they have
collected (``python -m tests.warm_kernels DIR``); the workers run the tests that need no DEM
meanwhile. It writes DIR/revs.h5 and DIR/selected.h5 (what :func:`make_smoke` makes, the
``smoke_files`` of every worker), runs a little of each FEM×DEM scheme on them (their REV
kernels, the explicit FE kernels; the two at once) and writes ``ready``; or ``failed`` with the
traceback.
"""

from __future__ import annotations

import subprocess
import sys
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs/smoke"


def make_smoke(d: Path) -> tuple[Path, Path]:
    """(revs.h5, selected.h5) of configs/smoke/revs.yaml in folder ``d``."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.revs import GenerateConfig
    from femdem_cli.experiments.generate import run_generate
    from femdem_cli.experiments.select import run_select

    cfg = load_config(SMOKE / "revs.yaml", GenerateConfig)
    run_generate(cfg, d / "revs.h5")
    run_select(d / "revs.h5", d / "selected.h5")
    return d / "revs.h5", d / "selected.h5"


def warm_scheme(d: Path, name: str) -> None:
    """A step of smoke run ``name`` (fem_homogeneous: implicit; fem_explicit) on the REVs in
    ``d``: its REV kernels (and the explicit FE kernels) compiled."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    strain = {"fem_homogeneous": 0.001, "fem_explicit": 0.0005}[name]
    cfg = load_config(SMOKE / f"{name}.yaml", FemBiaxialConfig,
                      [f"revs={d / 'selected.h5'}", f"loading.max_axial_strain={strain}"])
    run_fem_biaxial(cfg, d / f"warm_{name}.h5")


def main(d: Path, scheme: str | None = None) -> int:
    import femdem_cli.dem  # noqa: F401  (numba's settings first, as every command does)

    if scheme is not None:          # the explicit one, beside the implicit one
        warm_scheme(d, scheme)
        return 0
    try:
        make_smoke(d)
        # the two schemes' kernels on the two cores; "ready" only after them: a test that
        # ran a scheme before would compile its kernels again beside this (dask workers did,
        # three at a time)
        other = subprocess.Popen([sys.executable, "-m", "tests.warm_kernels", str(d),
                                  "fem_explicit"], cwd=ROOT)
        warm_scheme(d, "fem_homogeneous")
        if other.wait() != 0:
            raise RuntimeError("the explicit warm-up failed (its traceback is above)")
    except BaseException:
        (d / "failed").write_text(traceback.format_exc())
        raise
    (d / "ready").touch()
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), *sys.argv[2:]))
