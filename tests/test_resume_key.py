"""One rule for what a result may be continued by: config.base.resume_key (the config without
its executor settings), used by the batch files, the sweep and fem-biaxial alike."""

from __future__ import annotations

from pathlib import Path

import yaml

from femdem_cli.config.base import dump_config, load_config, resume_key, same_experiment
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.sweep import SweepConfig

ROOT = Path(__file__).resolve().parents[1]
FE = ROOT / "configs" / "smoke" / "fe_elastic.yaml"


def test_the_executor_never_decides_but_every_number_does():
    cfg = load_config(FE, FemBiaxialConfig)
    text = dump_config(cfg)
    moved = load_config(FE, FemBiaxialConfig, ["executor.kind=dask", "executor.workers=64",
                                               "executor.address=tcp://h:8786"])
    assert resume_key(text) == resume_key(cfg) == resume_key(moved)
    assert same_experiment(text, moved)
    for change in ("loading.max_axial_strain=0.02", "fem.ED=0.001", "mesh.nx=4"):
        other = load_config(FE, FemBiaxialConfig, [change])
        assert resume_key(other) != resume_key(cfg), change
        assert not same_experiment(text, other), change
    assert resume_key("") is None and resume_key("[1, 2") is None and resume_key("- a") is None
    assert not same_experiment("not: [yaml", cfg)


def test_a_sweeps_executor_settings_anywhere_are_left_out():
    """A sweep holds executors in its inline base, in `set`, in a run's `set` (dotted keys):
    none of them decides; the swept numbers do."""
    base = yaml.safe_load(FE.read_text())

    def sweep(executor_workers: int, kind: str, ed: float) -> SweepConfig:
        return SweepConfig.model_validate({
            "name": "s", "experiment": "fem-biaxial",
            "base": {**base, "executor": {"kind": kind, "workers": executor_workers}},
            "set": {"executor.workers": executor_workers, "loading.max_axial_strain": 0.004},
            "runs": [{"name": "a", "set": {"fem.ED": ed, "executor.kind": kind}}],
            "reference": "a"})

    assert resume_key(sweep(2, "serial", 0.01)) == resume_key(sweep(8, "threads", 0.01))
    assert resume_key(sweep(2, "serial", 0.01)) != resume_key(sweep(2, "serial", 0.02))
