"""Small inputs for the fault tests: a REV population and a selection made once per session."""

from __future__ import annotations

import pytest

from tests.faults.helpers import ROOT

SMOKE = ROOT / "configs/smoke"
# about half a second per REV: long enough to kill a run between REVs, short for CI
GEN = ["count=6", "n_particles=24", "preparation.shake_diameters=5",
       "preparation.min_iterations=500"]
# about half a second per test, six tests
BX = ["labels=[PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]", "IN=2.0e-4", "max_axial_strain=0.01"]


def sets(items):
    return [a for s in items for a in ("--set", s)]


@pytest.fixture(scope="session")
def reference_revs(tmp_path_factory):
    """An uninterrupted, serial generate-revs of GEN."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.revs import GenerateConfig
    from femdem_cli.experiments.generate import run_generate

    out = tmp_path_factory.mktemp("ref") / "revs.h5"
    run_generate(load_config(SMOKE / "revs.yaml", GenerateConfig, GEN), out)
    return out


@pytest.fixture(scope="session")
def reference_biaxial(tmp_path_factory, smoke_files):
    """An uninterrupted, serial dem-biaxial of BX on the smoke selection."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.experiments.dem_biaxial import run_dem_biaxial

    out = tmp_path_factory.mktemp("refbx") / "bx.h5"
    try:
        run_dem_biaxial(load_config(SMOKE / "dem_biaxial.yaml", DemBiaxialConfig, BX), out,
                        revs=smoke_files[1])
    except Exception as exc:  # a failed test still writes a complete file
        from femdem_cli.errors import RunFailed
        if not isinstance(exc, RunFailed):
            raise
    return out
