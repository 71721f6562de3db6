"""Result files for the plot tests: a real smoke REV population and a synthetic DEM biaxial file."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import pytest

os.environ.setdefault("NUMBA_CACHE_DIR", "/tmp/nc_plots")

from femdem_cli.io import dem_biaxial_file  # noqa: E402
from femdem_cli.io.h5 import write_provenance  # noqa: E402


@pytest.fixture(scope="session")
def rev_files(tmp_path_factory) -> dict:
    """revs.h5 (6 REVs of 40 disks, smoke config) and the selected.h5 made from it."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.revs import GenerateConfig
    from femdem_cli.experiments.generate import run_generate
    from femdem_cli.experiments.select import run_select

    tmp = tmp_path_factory.mktemp("plots_revs")
    root = Path(__file__).resolve().parents[2]
    cfg = load_config(root / "configs/smoke/revs.yaml", GenerateConfig)
    run_generate(cfg, tmp / "revs.h5")
    run_select(tmp / "revs.h5", tmp / "selected.h5")
    return {"revs": tmp / "revs.h5", "selected": tmp / "selected.h5", "count": cfg.count}


# peak q/σ0 and strain at peak of the synthetic runs; the stronger of each pair as in paper Table V
PEAKS = {"PF-A": (1.62, 0.021), "PF-B": (1.41, 0.030), "CN-A": (1.30, 0.018),
         "CN-B": (1.80, 0.025), "RS-A": (1.35, 0.027), "RS-B": (1.55, 0.022)}


def synthetic_run(peak: float, e_peak: float, residual: float = 0.9, n: int = 161) -> tuple:
    """Hardening to the peak then softening to a residual; the attributes as a runner would
    compute them from the curve (peak, its strain, mean over the last 2 % of strain)."""
    ea = np.linspace(0.0, 0.08, n)
    x = ea / e_peak
    q = np.where(x <= 1.0, peak * x * np.exp(1.0 - x),
                 residual + (peak - residual) * np.exp(-3.0 * (x - 1.0)))
    ev = -0.004 * np.sin(np.minimum(x, 1.0) * np.pi / 2) + 0.03 * np.maximum(ea - e_peak, 0.0)
    stress = np.zeros((n, 2, 2))
    stress[:, 0, 0] = -1.0
    stress[:, 1, 1] = -1.0 - q
    curves = {"axial_strain": ea, "q_over_p": q, "volumetric_strain": ev,
              "pf": 0.84 + ev, "cn": 4.1 - ea, "sliding_fraction": 0.1 * x / (1 + x),
              "kinetic_energy": np.full(n, 1e-8), "stress": stress}
    k = int(np.argmax(q))
    attrs = {"peak_q": float(q[k]), "strain_at_peak": float(ea[k]),
             "residual_q": float(q[ea >= 0.06].mean()), "wall_time": 1.0, "dem_steps": 1000,
             "lateral_error_max": 0.005, "lateral_error_mean": 0.001, "status": "ok",
             "cause": "", "rev_pf": 0.84, "rev_cn": 4.1, "rev_rs": 0.0}
    return curves, attrs


def write_biaxial(path: Path, peaks: dict = PEAKS) -> list[dict]:
    """A dem_biaxial.h5 laid out as dem_biaxial_file describes; returns the runs' attributes."""
    runs = []
    with h5py.File(path, "w") as f:
        write_provenance(f, "dem_biaxial", status="done")
        grp = f.create_group("runs")
        for label, (peak, e_peak) in peaks.items():
            curves, attrs = synthetic_run(peak, e_peak)
            attrs["label"] = label
            runs.append(attrs)
        strong = max(runs, key=lambda r: r["peak_q"])["label"]
        weak = min(runs, key=lambda r: r["peak_q"])["label"]
        for r in runs:
            r["rank"] = "strong" if r["label"] == strong else "weak" if r["label"] == weak else ""
            curves, _ = synthetic_run(*peaks[r["label"]])
            dem_biaxial_file.write_run(grp, r["label"], curves,
                                       {k: v for k, v in r.items() if k != "label"})
        dem_biaxial_file.write_summary(f, runs)
        f.attrs["strong"] = strong
        f.attrs["weak"] = weak
    return runs


@pytest.fixture
def make_biaxial():
    """``make_biaxial(path, peaks=PEAKS)``: write a synthetic dem_biaxial.h5 (for other label sets)."""
    return write_biaxial


@pytest.fixture
def peaks() -> dict:
    return dict(PEAKS)


@pytest.fixture
def biaxial_file(tmp_path) -> tuple[Path, list[dict]]:
    path = tmp_path / "dem_biaxial.h5"
    return path, write_biaxial(path)
