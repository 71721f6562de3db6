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


def test_a_refusal_names_each_key_that_differs_and_both_values():
    """Issue 29 item 5: "different config" said no more; now the dotted keys and their values
    (the file's, the command's), as --set takes them, the first four and how many more."""
    from femdem_cli.config.resume import differences, refusal

    cfg = load_config(FE, FemBiaxialConfig)
    text = dump_config(cfg)
    other = load_config(FE, FemBiaxialConfig, ["loading.max_axial_strain=0.02", "mesh.nx=3"])
    line = refusal(text, other, "x.h5")
    assert line == ("x.h5: was written with a different config: loading.max_axial_strain "
                    "(0.01 in the file, 0.02 now), mesh.nx (5 in the file, 3 now); cannot "
                    "--resume it (pass --overwrite to start again)")
    many = load_config(FE, FemBiaxialConfig, ["mesh.nx=3", "mesh.ny=4", "fem.ED=0.5",
                                              "fem.EF=0.5", "fem.max_iterations=7"])
    assert differences(text, many) == ["fem.ED", "fem.EF", "fem.max_iterations", "mesh.nx",
                                       "mesh.ny"]
    line = refusal(text, many, "x.h5")
    assert line.count(" now)") == 4 and "(+1 more)" in line
    assert refusal(text, cfg, "x.h5") is None
    assert "unreadable" in refusal("[1, 2", cfg, "x.h5")


def test_keys_that_change_no_number_are_not_compared():
    """fem.checkpoint_every (how often the file is written: a resume redoes the rows since, to
    the same bits) and every executor key change no number: a resume may change them."""
    from femdem_cli.config.resume import refusal

    cfg = load_config(FE, FemBiaxialConfig)
    operational = load_config(FE, FemBiaxialConfig, ["fem.checkpoint_every=0",
                                                     "executor.kind=threads",
                                                     "executor.workers=7"])
    assert refusal(dump_config(cfg), operational, "x.h5") is None
    assert resume_key(cfg) == resume_key(operational)


def test_input_paths_are_compared_by_content_where_the_result_recorded_hashes():
    """`--revs s.h5` then `--resume --revs /abs/s.h5`: the path is not what decides, the bytes
    are (io/inputs.py checks them); a result without recorded hashes still compares paths."""
    from femdem_cli.config.resume import differences

    rel = load_config(FE, FemBiaxialConfig, ["revs=s.h5", "ranking=b.h5"])
    moved = load_config(FE, FemBiaxialConfig, ["revs=/abs/s.h5", "ranking=/x/b.h5"])
    text = dump_config(rel)
    assert differences(text, moved, inputs_by_content=True) == []
    assert differences(text, moved, inputs_by_content=False) == ["ranking", "revs"]
    # the other keys still count; an input given no more is its reader's to miss (a pattern
    # of strong/weak labels needs its ranking), one given anew is hashed against the record
    changed = load_config(FE, FemBiaxialConfig, ["revs=/abs/s.h5", "mesh.nx=2"])
    assert differences(text, changed, inputs_by_content=True) == ["mesh.nx"]


def test_a_sweeps_operational_keys_anywhere_are_left_out_and_its_own_keys_named():
    from femdem_cli.config.resume import differences

    base = yaml.safe_load(FE.read_text())

    def sweep(every: float, keep: bool, ed: float) -> SweepConfig:
        return SweepConfig.model_validate({
            "name": "s", "experiment": "fem-biaxial",
            "base": {**base, "fem": {**base["fem"], "checkpoint_every": every}},
            "set": {"fem.checkpoint_every": every, "loading.max_axial_strain": 0.004},
            "runs": [{"name": "a", "set": {"fem.ED": ed, "fem.checkpoint_every": every}}],
            "reference": "a", "keep_results": keep})

    text = dump_config(sweep(60.0, True, 0.01))
    assert differences(text, sweep(0.0, False, 0.01)) == []
    assert differences(text, sweep(0.0, False, 0.02)) == ["runs.0.set.fem.ED"]


def test_an_option_newer_than_the_file_at_its_default_is_no_difference():
    """A file written before an option existed holds no such key: resumed with the option at
    its default (which computes what the older version did) it continues; with the option set
    otherwise, or with a key the file does hold changed, it is refused."""
    from femdem_cli.config.resume import differences

    explicit = ROOT / "configs" / "smoke" / "fem_explicit.yaml"
    cfg = load_config(explicit, FemBiaxialConfig)
    data = yaml.safe_load(dump_config(cfg))
    del data["fem"]["explicit"]["rev_stress"]             # the file predates the option
    old = yaml.safe_dump(data)
    assert differences(old, cfg) == []
    other = load_config(explicit, FemBiaxialConfig, ["fem.explicit.rev_stress=rate_free"])
    assert differences(old, other) == ["fem.explicit.rev_stress"]
    moved = load_config(explicit, FemBiaxialConfig, ["fem.explicit.damping=0.5"])
    assert differences(old, moved) == ["fem.explicit.damping"]


def test_a_group_of_options_newer_than_the_file_counts_as_a_whole():
    """A file predating a whole optional group (lazy REVs, off by default): resumed with the
    group off it continues; with the group on, even at its members' defaults, it is refused —
    the group's default is off, not its members' values."""
    from femdem_cli.config.resume import differences

    explicit = ROOT / "configs" / "smoke" / "fem_explicit.yaml"
    cfg = load_config(explicit, FemBiaxialConfig)
    data = yaml.safe_load(dump_config(cfg))
    del data["fem"]["explicit"]["lazy"]
    old = yaml.safe_dump(data)
    assert differences(old, cfg) == []
    lazy = load_config(explicit, FemBiaxialConfig, ["fem.explicit.lazy={}"])
    assert "fem.explicit.lazy.threshold" in differences(old, lazy)
