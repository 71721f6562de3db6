"""Overrides (issue 29, item 2): mappings merge key by key everywhere (``--set``, a sweep's
``set``, its runs' and its reference's), and a key that cannot exist is an error naming the
``--set`` that gave it, exit 2, one line (``femdem_cli/config/keys.py``)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.sweep import SweepConfig
from femdem_cli.errors import InputError
from femdem_cli.experiments.sweep import plan
from tests.faults.helpers import one_line

ROOT = Path(__file__).resolve().parents[1]
# fem.explicit: transit 1e-3, ramp 5, damping 0.7, safety 0.5, rows 2.5e-4
EXPLICIT = ROOT / "configs/smoke/fem_explicit.yaml"
SWEEP = ROOT / "configs/sweeps/smoke/implicit_explicit.yaml"  # reference: explicit at 1e-4


def explicit_keys(cfg) -> tuple:
    e = cfg.fem.explicit
    return e.transit_strain, e.ramp_transits, e.damping, e.safety, e.row_every


# ------------------------------------------------------------------------------ merging
def test_a_mapping_set_keeps_the_blocks_other_keys():
    """Before: ``fem.explicit={damping: 0.5}`` replaced the block, and the file's transit
    strain, ramp and row spacing silently fell back to their defaults."""
    cfg = load_config(EXPLICIT, FemBiaxialConfig, ["fem.explicit={damping: 0.5}"])
    assert explicit_keys(cfg) == (1.0e-3, 5.0, 0.5, 0.5, 2.5e-4)
    assert cfg.fem.scheme == "explicit"
    # at any depth, and for a block the file gives in full (its workers stay 1, not 2)
    cfg = load_config(EXPLICIT, FemBiaxialConfig, ["fem={explicit: {safety: 0.4}}",
                                                   "executor={kind: threads}"])
    assert explicit_keys(cfg) == (1.0e-3, 5.0, 0.7, 0.4, 2.5e-4)
    assert (cfg.executor.kind, cfg.executor.workers) == ("threads", 1)
    # a list is a value: it is replaced, not merged
    cfg = load_config(EXPLICIT, FemBiaxialConfig, ["pattern.labels=[RS-A]"])
    assert cfg.pattern.labels == ["RS-A"]


def test_a_merged_set_does_not_take_the_blame_for_the_files_error(tmp_path):
    """An error in a key the --set did not write names the file's line, not the --set."""
    p = tmp_path / "c.yaml"
    text = EXPLICIT.read_text().replace("safety: 0.5", "safety: 5")
    p.write_text(text)
    line = 1 + next(i for i, t in enumerate(text.splitlines()) if "safety: 5" in t)
    with pytest.raises(InputError) as exc:
        load_config(p, FemBiaxialConfig, ["fem.explicit={damping: 0.5}"])
    assert str(exc.value).startswith(f"{p}:{line}: fem.explicit.safety: Input should be less than")


def test_a_reference_given_as_a_nested_mapping_merges_into_the_base():
    """Before: ``reference.set.fem.explicit.safety=0.4`` replaced the base's whole ``fem``
    block: the reference ran implicit with default numerics and every error was measured
    against it (exit 0)."""
    cfg = load_config(SWEEP, SweepConfig, ["reference.set.fem.explicit.safety=0.4"])
    ref = next(r for r in plan(cfg, SWEEP)[0] if r.reference)
    assert ref.name == "explicit-1e-4" and ref.config.fem.scheme == "explicit"
    assert explicit_keys(ref.config) == (1.0e-4, 10.0, 0.7, 0.4, 2.5e-4)
    assert ref.config.fem.ED == 0.01   # the base's implicit numerics stay too


def test_a_sweeps_mapping_overrides_merge_into_the_base(tmp_path):
    """A sweep's ``set`` and a run's ``set`` whose values are mappings (a block, or a dotted
    key naming a block) merge into the base and into each other, key by key."""
    data = {"name": "m", "experiment": "fem-biaxial", "base": str(EXPLICIT),
            "set": {"fem.explicit": {"damping": 0.6}},
            "runs": [{"name": "a", "set": {"fem": {"explicit": {"safety": 0.4}}}}],
            "reference": {"name": "ref", "set": {"fem": {"explicit": {"safety": 0.3}},
                                                 "fem.explicit.row_every": 5.0e-4}}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    runs = {r.name: r.config for r in plan(load_config(p, SweepConfig), p)[0]}
    assert explicit_keys(runs["a"]) == (1.0e-3, 5.0, 0.6, 0.4, 2.5e-4)
    assert explicit_keys(runs["ref"]) == (1.0e-3, 5.0, 0.6, 0.3, 5.0e-4)
    assert runs["a"].mesh.ny == 2 and runs["a"].fem.scheme == "explicit"


def test_an_item_of_a_list_is_set_by_its_index():
    """``runs.0.set...`` (before: "runs: Input should be a valid list")."""
    before = {r.name: r.config for r in plan(load_config(SWEEP, SweepConfig), SWEEP)[0]}
    cfg = load_config(SWEEP, SweepConfig, ["runs.1.set.fem.EF=0.01"])
    runs = {r.name: r.config for r in plan(cfg, SWEEP)[0]}
    assert (before["implicit-EF-0.005"].fem.EF, runs["implicit-EF-0.005"].fem.EF) == (0.005, 0.01)
    assert runs["implicit"] == before["implicit"]
    cfg = load_config(EXPLICIT, FemBiaxialConfig, ["pattern.labels.0=RS-A"])
    assert cfg.pattern.labels == ["RS-A"]


# ------------------------------------------------------------------------------ bad keys
@pytest.mark.parametrize("item,says", [
    ("fem..explicit.damping=0.5", "fem..explicit.damping: a part of the key is empty"),
    ("fem.explicit.damping.sub=1", "fem.explicit.damping.sub: cannot exist: "
                                   "fem.explicit.damping is a number, it holds no keys"),
    ("fem.explicit={damping: {sub: 1}}", "fem.explicit.damping.sub: cannot exist"),
    ("revs.x=1", "revs.x: cannot exist: revs is a path"),
    ("pattern.labels.7=A", "pattern.labels.7: no such item (the list has 1)"),
    ("pattern.labels.x=A", "pattern.labels is a list; give an item's index"),
    (".mesh=1", ".mesh: a part of the key is empty"),
])
@pytest.mark.parametrize("command", ["show-config", "fem-biaxial"])
def test_a_key_that_cannot_exist_names_the_set(cli, tmp_path, command, item, says):
    """Exit 2, one line, naming the --set (before: a line of the config file, or a key
    silently made)."""
    out = ["--out", tmp_path / "f.h5"] if command == "fem-biaxial" else []
    r = cli(command, EXPLICIT, "--set", item, *out)
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    key, _, text = item.partition("=")
    assert line.startswith(f"error: --set {key}={yaml.safe_load(text)!r}: ")
    assert says in line
    assert not (tmp_path / "f.h5").exists()


@pytest.mark.parametrize("item,says", [
    ("set.fem.explicit.damping.x=1", "set.fem.explicit.damping.x: cannot exist: "
                                     "fem.explicit.damping is a number"),
    ("set.fem..explicit=1", "set.fem..explicit: a part of the key is empty"),
    ("reference.set.fem.explicit.dampin=1", "reference.set.fem.explicit.dampin: unknown key"),
    ("runs.0.set={fem: {explicit: {damping: {x: 1}}}}",
     "runs.0.set.fem.explicit.damping.x: cannot exist"),
    ("grid.fem.explicit.saftey=[0.3]", "grid.fem.explicit.saftey: unknown key"),
    ("runs.9.set.fem.ED=1", "runs.9: no such item (the list has 4)"),
])
def test_a_sweep_key_that_cannot_exist_names_the_set(cli, tmp_path, item, says):
    """The sweep's own overrides are keys of its experiment's config: checked against it at
    once (before: an error naming the base file's run, or for the runs a list error)."""
    r = cli("sweep", SWEEP, "--set", item, "--out", tmp_path / "s.h5")
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert line.startswith(f"error: --set {item.partition('=')[0]}="), line
    assert says in line
    assert not (tmp_path / "s.h5").exists()


def test_a_sweep_files_key_that_cannot_exist_names_its_line(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(SWEEP.read_text().replace("runs:\n", "set: {fem.explicit.damping.x: 1}\nruns:\n"))
    with pytest.raises(InputError) as exc:
        load_config(p, SweepConfig)
    line = SWEEP.read_text().splitlines().index("runs:") + 1
    assert str(exc.value) == (f"{p}:{line}: set: fem.explicit.damping.x: cannot exist: "
                              "fem.explicit.damping is a number, it holds no keys")


def test_the_sweeps_file_is_named_when_grid_points_read_alike(tmp_path):
    """Two grid points whose names read alike: the error names the sweep file."""
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({"name": "g", "experiment": "fem-biaxial", "base": str(EXPLICIT),
                                 "grid": {"fem.explicit.damping": [0.5, 0.50]},
                                 "reference": {"name": "r", "set": {}}}))
    with pytest.raises(InputError) as exc:
        plan(load_config(p, SweepConfig), p)
    assert str(exc.value) == f"{p}: runs: names given twice: damping=0.5"
