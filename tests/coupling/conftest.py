"""Fixtures of the coupling tests: the smoke REVs (selected.h5), a ranking file (dem_biaxial.h5)
and a writer of fem-biaxial configs derived from configs/smoke/fem_homogeneous.yaml."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs/smoke/fem_homogeneous.yaml"


@pytest.fixture(scope="session")
def selected(smoke_files) -> Path:
    return smoke_files[1]


@pytest.fixture(scope="session")
def ranking(selected, tmp_path_factory) -> Path:
    from femdem_cli.config.base import load_config
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.experiments.dem_biaxial import run_dem_biaxial

    out = tmp_path_factory.mktemp("ranking") / "dem_biaxial.h5"
    cfg = load_config(ROOT / "configs/smoke/dem_biaxial.yaml", DemBiaxialConfig,
                      ["labels=[PF-A, CN-B]", "max_axial_strain=0.004"])
    run_dem_biaxial(cfg, out, revs=selected)
    return out


def smoke_dict(path: Path = SMOKE, **changes) -> dict:
    """A smoke config as a dict with dotted-key changes."""
    d = yaml.safe_load(Path(path).read_text())
    d = copy.deepcopy(d)
    for k, v in changes.items():
        node = d
        keys = k.split(".")
        for key in keys[:-1]:
            node = node.setdefault(key, {})
        node[keys[-1]] = v
    return d


@pytest.fixture
def fem_cfg(tmp_path, selected):
    """fem_cfg(**dotted_changes) -> a loaded FemBiaxialConfig reading the smoke selected.h5."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    def make(**changes):
        d = smoke_dict(revs=str(selected), **changes)
        p = tmp_path / f"cfg{len(list(tmp_path.glob('cfg*.yaml')))}.yaml"
        p.write_text(yaml.safe_dump(d))
        return load_config(p, FemBiaxialConfig)

    return make


def same_results(a, b, *, skip=("wall_time", "material_time", "fe_time", "io_time")) -> list[str]:
    """Names of the datasets that differ between two FemResults (timing columns skipped)."""
    bad = [k for k in a.steps if k not in skip and not np.array_equal(a.steps[k], b.steps[k], equal_nan=True)]
    bad += [k for k in a.fields if not np.array_equal(a.fields[k], b.fields[k], equal_nan=True)]
    return bad
