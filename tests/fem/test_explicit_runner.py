"""The explicit scheme through the runner with a verification law (seconds): a budget stop is
its own resumable status, the quasi-static verdict reads every row (any output spacing, and a
resumed run keeps its first warning), and an unstable run counts the work after its last row."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import RunFailed
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import read_fem
from tests.coupling.test_explicit_runs import interrupt_at
from tests.fem.conftest import same_results

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke" / "fe_elastic.yaml"


def config(tmp_path, name="c.yaml", **explicit) -> FemBiaxialConfig:
    d = yaml.safe_load(SMOKE.read_text())
    d["mesh"].update(nx=2, ny=4)
    d["loading"]["max_axial_strain"] = explicit.pop("strain", 0.004)
    d["fem"] = {"scheme": "explicit", "checkpoint_every": explicit.pop("checkpoint_every", 0.0),
                "explicit": {"transit_strain": 1e-3, "ramp_transits": 2, "row_every": 5e-4,
                             **explicit}}
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return load_config(p, FemBiaxialConfig)


def test_a_budget_stop_is_resumable_and_resumes_bitwise(tmp_path):
    whole = tmp_path / "whole.h5"
    run_fem_biaxial(config(tmp_path), whole)
    ref = read_fem(whole)
    assert ref.status == "completed"
    total = int(ref.attrs["macro_steps_total"])
    out = tmp_path / "cut.h5"
    with pytest.raises(RunFailed, match="budget_reached"):
        run_fem_biaxial(config(tmp_path, max_macro_steps=total // 2), out)
    cut = read_fem(out)
    assert cut.status == "budget_reached" and "max_macro_steps" in cut.cause
    # the rows of the last checkpoint (one every row here), and their totals
    assert 1 < cut.n_steps < ref.n_steps
    assert cut.attrs["macro_steps_total"] == int(np.sum(cut.steps["macro_steps"])) <= total // 2
    # the same budget stops at the same place again; a larger one continues to the same bits
    with pytest.raises(RunFailed, match="budget_reached"):
        run_fem_biaxial(config(tmp_path, max_macro_steps=total // 2), out, resume=True)
    run_fem_biaxial(config(tmp_path, max_macro_steps=10 * total), out, resume=True)
    back = read_fem(out)
    assert back.status == "completed" and same_results(ref, back) == []


def not_quasi_static(tmp_path, name, **kw):
    """A fast platen (transit strain 1 %): neither quasi-static nor stable for long."""
    out = tmp_path / f"{name}.h5"
    run_fem_biaxial(config(tmp_path, f"{name}.yaml", transit_strain=0.01, ramp_transits=0,
                           safety=0.5, **kw), out)
    return read_fem(out)


def test_the_quasi_static_verdict_does_not_depend_on_the_output_spacing(tmp_path):
    fine = not_quasi_static(tmp_path, "fine", row_every=5e-4)
    coarse = not_quasi_static(tmp_path, "coarse", row_every=4e-3)     # one row
    for r in (fine, coarse):
        assert r.attrs["quasi_static"] is False or r.attrs["quasi_static"] == 0
        assert "explicit run not quasi-static" in r.attrs["warnings"]
    assert coarse.n_steps == 2


def test_a_resumed_run_keeps_its_first_warning(tmp_path, monkeypatch):
    ref = not_quasi_static(tmp_path, "ref", row_every=5e-4)
    first = next(w for w in ref.attrs["warnings"].split("\n") if "quasi-static" in w)
    cfg = config(tmp_path, "r.yaml", transit_strain=0.01, ramp_transits=0, row_every=5e-4)
    out = tmp_path / "r.h5"
    interrupt_at(monkeypatch, 6, cfg, out)
    run_fem_biaxial(cfg, out, resume=True)
    back = read_fem(out)
    assert same_results(ref, back) == []
    assert first in back.attrs["warnings"].split("\n")
    assert not back.attrs["quasi_static"]


def test_an_unstable_run_counts_the_work_after_its_last_row(tmp_path):
    """safety 1.5: the time step is above the bound and the guard trips between rows; the run
    ends with a partial row holding the macro steps since the last full one, and the strain
    the cause names is that row's."""
    out = tmp_path / "u.h5"
    with pytest.raises(RunFailed, match="unstable"):
        run_fem_biaxial(config(tmp_path, safety=1.5, row_every=2e-3, strain=0.01), out)
    r = read_fem(out)
    assert r.status == "unstable"
    ea = r.steps["axial_strain"]
    # the last row is off the output grid (a partial one), and the cause names its strain
    assert not np.isclose(ea[-1] / 2e-3, round(ea[-1] / 2e-3))
    assert f"{ea[-1]:.6g}" in r.cause
    assert r.steps["macro_steps"][-1] >= 1
    assert r.attrs["macro_steps_total"] == int(np.sum(r.steps["macro_steps"]))
