"""'Model no more than a scene needs': each warning fires on a config built to trigger it and
stays silent where it does not apply (the shipped paper configs included)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import h5py
import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.experiments import advice

ROOT = Path(__file__).resolve().parents[2]
PAPER_FEM = sorted((ROOT / "configs/paper").glob("fem_*.yaml"))


def test_shipped_paper_configs_earn_no_config_warning():
    assert len(PAPER_FEM) >= 10
    for p in PAPER_FEM:
        cfg = load_config(p, FemBiaxialConfig)
        assert advice.fem_config_warnings(cfg, 400) == [], p


def test_pm_below_the_stress_noise_is_flagged(fem_cfg):
    low = fem_cfg(**{"fem.tangent.PM": 1e-8})
    (w,) = advice.fem_config_warnings(low, 40)
    assert w.startswith("fem.tangent.PM = 1e-08") and "noise" in w
    # the same PM is no concern where no perturbation measures the tangent
    assert advice.fem_config_warnings(fem_cfg(**{"fem.tangent.PM": 1e-8,
                                                 "fem.tangent.method": "condensed"}), 40) == []
    assert advice.fem_config_warnings(fem_cfg(**{"fem.tangent.PM": 1e-7}), 40) == []


def test_scale_an_rev_wider_than_its_gauss_point(fem_cfg):
    # 400 grains of diameter 0.05 fill a square of side 0.96; a Gauss point of the 1 x 2 mesh
    # of a 1 x 2 specimen stands for half an element: 0.5
    big = fem_cfg(**{"scale": {"grain_diameter": 0.05}})
    ws = advice.fem_config_warnings(big, 400)
    assert any("cannot resolve the REV" in w for w in ws)
    # and its 8 REVs of 400 grains (3200) outnumber a direct DEM's 0.85 * 2 / (pi 0.05^2 / 4) = 866
    assert any("more than this scene needs" in w for w in ws)
    fine = fem_cfg(**{"scale": {"grain_diameter": 1e-3}})
    assert advice.fem_config_warnings(fine, 400) == []


def test_min_iterations_warning_threshold():
    cfg = SimpleNamespace(dem=SimpleNamespace(min_iterations=10000, LE=2))
    from femdem_cli.fem.material import LawCost

    def law(forced):
        return SimpleNamespace(cost=lambda: LawCost(particle_steps=100.0, calls=8,
                                                    forced_particle_steps=forced))

    assert "60% of the DEM steps" in advice.min_iterations_warning(cfg, law(60.0))
    assert "(8 REV calls)" in advice.min_iterations_warning(cfg, law(60.0))
    assert advice.min_iterations_warning(cfg, law(30.0)) is None


def test_sampling_finer_than_a_time_step():
    assert advice.sampling_warning(1e-4, 1e-6) is None
    assert "at most one sample a step" in advice.sampling_warning(1e-7, 1e-6)


def _warnings(path: Path) -> str:
    with h5py.File(path) as f:
        return str(f.attrs["warnings"])


@pytest.mark.parametrize("minimum, fires", [(2000, True), (0, False)])
def test_min_iterations_warning_on_real_runs(tmp_path, fem_cfg, minimum, fires):
    """The smoke REVs are in equilibrium at the first check of every call (measured): a minimum
    of 2000 steps is mostly forced relaxation, none is forced without a minimum."""
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    cfg = fem_cfg(**{"dem.min_iterations": minimum, "loading.max_axial_strain": 0.002})
    out = tmp_path / f"m{minimum}.h5"
    run_fem_biaxial(cfg, out)
    assert ("dem.min_iterations = 2000" in _warnings(out)) is fires
    with h5py.File(out) as f:
        forced, total = f.attrs["forced_dem_steps_this_invocation"], f.attrs["dem_steps_total"]
    assert bool(forced > 0.5 * total) is fires
    if not fires:
        assert forced == 0


@pytest.mark.parametrize("sample_every, fires", [(1e-8, True), (2e-4, False)])
def test_sampling_warning_on_a_real_dem_biaxial(tmp_path, selected, sample_every, fires):
    """At IN 1e-3 a 40-disk smoke REV strains by about 1e-6 a time step: 1e-8 is finer."""
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.experiments.dem_biaxial import run_dem_biaxial

    cfg = load_config(ROOT / "configs/smoke/dem_biaxial.yaml", DemBiaxialConfig,
                      ["labels=[PF-A]", "max_axial_strain=0.0005", f"sample_every={sample_every}"])
    run_dem_biaxial(cfg, tmp_path / "b.h5", revs=selected)
    assert ("sample_every = 1e-08" in _warnings(tmp_path / "b.h5")) is fires
