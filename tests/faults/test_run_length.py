"""A run's length has a bound, as its memory has (issue 29): an explicit run estimated to take
more than ``limits.MAX_MACRO_STEPS`` macro steps, or REVs more than
``fem_dem.MAX_STEPS_PER_REV`` DEM steps each, is refused before any work, exit 2, one line with
the estimate and the key that drives it; the memory refusal names its key too and prints a
size a person can read; ``--max-memory`` beyond any machine is too large."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from femdem_cli.config import limits
from femdem_cli.config.base import load_config, read_yaml
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.kinds import model_for
from femdem_cli.config.sweep import SweepConfig
from femdem_cli.errors import InputError
from tests.faults.conftest import SMOKE
from tests.faults.helpers import one_line

ROOT = Path(__file__).resolve().parents[2]
ELASTIC = SMOKE / "fe_elastic.yaml"
EXPLICIT = SMOKE / "fem_explicit.yaml"
# the elastic smoke config on the explicit scheme's 2 x 4 verification mesh
ELASTIC_EXPLICIT = ["mesh.nx=2", "mesh.ny=4", "fem.scheme=explicit",
                    "loading.max_axial_strain=0.01",
                    "fem.explicit={transit_strain: 1.0e-3, ramp_transits: 10, row_every: 1.0e-3}"]


# ------------------------------------------------------------------------------ macro steps
@pytest.mark.parametrize("item,says", [
    # 0.004 / 1e-300 transits of 3.8 x 2 / (0.5 x 1) steps each
    ("fem.explicit.transit_strain=1e-300", "fem.explicit.transit_strain=1e-300 (raise it"),
    ("fem.explicit.safety=1e-6", "fem.explicit.safety=1e-06 (raise it"),
])
def test_an_absurdly_long_explicit_run_is_refused_with_its_estimate(cli, tmp_path, smoke_files,
                                                                    item, says):
    """Before: accepted, and the run went on silently for hours (here its macro-step budget
    is cut to 1000 so that the old code ends: exit 1, after the steps)."""
    out = tmp_path / "f.h5"
    r = cli("fem-biaxial", EXPLICIT, "--revs", smoke_files[1], "--out", out, "--set", item,
            "--set", "fem.explicit.max_macro_steps=1000")
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert says in line and "macro steps by its estimate" in line
    assert f"beyond the {limits.MAX_MACRO_STEPS:.0e} a run may take" in line
    assert not out.exists()
    cfg = load_config(EXPLICIT, FemBiaxialConfig, [item])
    assert f"needs about {limits.macro_steps(cfg)[0]:.3g} macro steps" in line


def test_an_unbounded_estimate_and_the_rows_are_refused_too():
    """A transit strain that makes the estimate overflow, and rows finer than the bound (each
    row ends a macro step)."""
    for item, says in [("fem.explicit.transit_strain=5e-324", "needs unboundedly many macro"),
                       ("fem.explicit.row_every=1e-9", "fem.explicit.row_every=1e-09: 4e+06 "
                                                       "output rows, each at least one macro")]:
        cfg = load_config(EXPLICIT, FemBiaxialConfig, [item])
        with pytest.raises(InputError) as exc:
            limits.check_macro_steps(cfg)
        assert says in str(exc.value)


@pytest.mark.parametrize("transit", [1.0e-3, 1.0e-4])
def test_the_estimate_is_the_runs_macro_steps(tmp_path, transit):
    """The estimate against a run (linear elastic, 2 x 4, to 1 %): the constant K = 3.8 is the
    least measured, so the estimate may fall short of the run by what K varies (3.8-4.7: up
    to 24 % more once REVs localise; 0-4 % for an elastic law and before the peak) and never
    exceeds it."""
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
    from femdem_cli.io.fem_file import read_fem

    cfg = load_config(ELASTIC, FemBiaxialConfig,
                      ELASTIC_EXPLICIT + [f"fem.explicit.transit_strain={transit}"])
    run_fem_biaxial(cfg, tmp_path / "f.h5")
    ran = int(np.sum(read_fem(tmp_path / "f.h5", fields=False).steps["macro_steps"]))
    estimate = limits.macro_steps(cfg)[0]
    assert estimate <= ran <= 1.05 * estimate, (estimate, ran)


def _shipped_explicit():
    from femdem_cli.experiments.sweep import plan

    for p in sorted((ROOT / "configs").glob("**/*.yaml")):
        model = model_for(None, read_yaml(p)[0])
        cfg = load_config(p, model)
        if model is FemBiaxialConfig:
            yield p.name, cfg
        elif model is SweepConfig and cfg.experiment == "fem-biaxial":
            yield from ((f"{p.name}::{r.name}", r.config) for r in plan(cfg, p)[0])


def test_every_shipped_explicit_config_is_well_within_the_bound():
    """The bound holds a margin of 10 over every shipped explicit config (the largest,
    10 x 20 to 8 %, estimated 61 560), and every one of them is accepted."""
    estimates = {name: limits.macro_steps(c)[0] for name, c in _shipped_explicit()
                 if c.fem.scheme == "explicit"}
    assert len(estimates) >= 40
    assert max(estimates.values()) * 10 < limits.MAX_MACRO_STEPS, max(estimates.items(),
                                                                     key=lambda kv: kv[1])
    for name, c in _shipped_explicit():
        limits.check_macro_steps(c)


# ------------------------------------------------------------------------------ DEM steps
def _law(cfg):
    from femdem_cli.experiments.fem_dem import make_dem_law

    return make_dem_law(cfg, np.array(["CN-A", "CN-A"], dtype=object))


def _floor_at_unit_IN(cfg) -> float:
    """DEM steps of the smoke REV CN-A strained to max_axial_strain at dem.IN = 1."""
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step
    from femdem_cli.io.revs_file import load_revs

    (_, st, mat, _), = load_revs(cfg.revs, ["CN-A"])
    mat = mat.with_(f_dt=cfg.dem.f_dt, integrator=cfg.dem.integrator)
    rate = inertial_rate(1.0, st.mean_diameter(), mat.density, mat.pressure)
    return cfg.loading.max_axial_strain / (rate * time_step(st.radius, mat))


def test_revs_that_would_take_too_many_dem_steps_are_refused(smoke_files):
    """An explicit run to 4 % at an IN that asks 2e8 DEM steps of each REV: each call (a row of
    2.5e-4) is within its own bound, the run is not (before: accepted, hours of DEM); an IN
    ten times larger (2e7 steps) is accepted."""
    from femdem_cli.experiments.fem_dem import MAX_STEPS_PER_REV

    base = [f"revs={smoke_files[1]}", "loading.max_axial_strain=0.04"]
    floor1 = _floor_at_unit_IN(load_config(EXPLICIT, FemBiaxialConfig, base))
    slow = floor1 / (2 * MAX_STEPS_PER_REV)
    cfg = load_config(EXPLICIT, FemBiaxialConfig, base + [f"dem.IN={slow}"])
    with pytest.raises(InputError) as exc:
        _law(cfg)
    assert str(exc.value).startswith(f"dem.IN={slow:g}: each REV would take at least 2e+08 DEM "
                                     "steps over the run (CN-A: 2e+08 to strain it to "
                                     "loading.max_axial_strain=0.04 at dem.IN=")
    _law(load_config(EXPLICIT, FemBiaxialConfig, base + [f"dem.IN={10 * slow}"]))


def test_implicit_relaxation_beyond_the_bound_names_min_iterations(smoke_files):
    """Implicit: dem.min_iterations of relaxation at each of the fewest load steps (0.08 x 2 /
    2e-3 = 80) with 3e6 each is 2.4e8 DEM steps of each REV, though each call (3e6 + a step's
    strain) is within its bound; 3e5 each is accepted."""
    base = [f"revs={smoke_files[1]}", "loading.max_axial_strain=0.08", "dem.max_iterations=3000000"]
    cfg = load_config(SMOKE / "fem_homogeneous.yaml", FemBiaxialConfig,
                      base + ["dem.min_iterations=3000000"])
    with pytest.raises(InputError) as exc:
        _law(cfg)
    assert str(exc.value).startswith("dem.min_iterations=3000000: each REV would take at least "
                                     "2.4e+08 DEM steps over the run")
    assert "at least 80 load steps (fem.max_step=0.002)" in str(exc.value)
    _law(load_config(SMOKE / "fem_homogeneous.yaml", FemBiaxialConfig,
                     base + ["dem.min_iterations=300000"]))


# ------------------------------------------------------------------------------ memory
@pytest.mark.parametrize("sets,starts", [
    (ELASTIC_EXPLICIT + ["fem.explicit.row_every=1e-7"],
     "error: fem.explicit.row_every=1e-07: 1e+05 output rows of 8 elements need about "),
    (["fem.max_step=1e-6", "fem.min_step=1e-6", "fem.initial_step=1e-6"],
     "error: fem.max_step=1e-06: at least 2e+04 load steps (rows) of 50 elements need about "),
])
def test_the_memory_refusal_names_the_key_that_drives_it(cli, tmp_path, sets, starts):
    """Rows, not the mesh, make these estimates: the line names row_every / max_step and what
    to change (before: "mesh.nx=..., use a coarser mesh")."""
    args = [a for s in sets for a in ("--set", s)]
    r = cli("fem-biaxial", ELASTIC, *args, "--max-memory", "100M", "--out", tmp_path / "f.h5")
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert line.startswith(starts), line
    assert "(fewer rows) or raise --max-memory" in line
    assert not (tmp_path / "f.h5").exists()


@pytest.mark.parametrize("step,size", [
    ("1e-300", "need about 3e+302 bytes (more than any machine has) by the memory estimate"),
    ("1e-320", "need an unbounded amount (more than any machine has) by the memory estimate"),
])
def test_an_absurd_estimate_prints_a_size_a_person_can_read(cli, tmp_path, step, size):
    """Before: 1e-300 printed a 290-digit number of GiB, 1e-320 was exit 3 (OverflowError)."""
    r = cli("fem-biaxial", ELASTIC, "--set", f"fem.max_step={step}", "--set",
            f"fem.min_step={step}", "--set", f"fem.initial_step={step}", "--out",
            tmp_path / "f.h5")
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert size in line and len(line) < 400, line


@pytest.mark.parametrize("value", ["1e400", "1e19", "9e9G"])
def test_a_limit_beyond_any_machine_is_too_large(cli, tmp_path, value):
    """Before: ``1e400`` (infinity) read "must be a positive size"."""
    r = cli("fem-biaxial", ELASTIC, "--max-memory", value, "--out", tmp_path / "f.h5")
    assert r.exit_code == 2, r.output
    assert one_line(r.output) == (f"error: --max-memory '{value}': too large (more than 8.0 EiB "
                                  "(9.22e+18 bytes), more than any machine has); give e.g. 16G")
