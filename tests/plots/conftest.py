"""Result files for the plot tests: a real smoke REV population and a synthetic DEM biaxial file."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from femdem_cli.io import dem_biaxial_file
from femdem_cli.io.h5 import write_provenance


@pytest.fixture(scope="session")
def rev_files(smoke_files) -> dict:
    """revs.h5 (6 REVs of 40 disks, smoke config) and the selected.h5 made from it: the
    session's ``smoke_files`` (tests/conftest.py), read only; ``count``: the REVs its config
    asks for."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.revs import GenerateConfig

    root = Path(__file__).resolve().parents[2]
    count = load_config(root / "configs/smoke/revs.yaml", GenerateConfig).count
    return {"revs": smoke_files[0], "selected": smoke_files[1], "count": count}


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
             "lateral_error_max": 0.005, "lateral_error_mean": 0.001, "status": "completed",
             "cause": "", "rev_pf": 0.84, "rev_cn": 4.1, "rev_rs": 0.0}
    return curves, attrs


def write_biaxial(path: Path, peaks: dict = PEAKS) -> list[dict]:
    """A dem_biaxial.h5 laid out as dem_biaxial_file describes; returns the runs' attributes."""
    runs = []
    with h5py.File(path, "w") as f:
        write_provenance(f, "dem_biaxial", status="completed")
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


# ------------------------------------------------------------------ synthetic fem_biaxial files
FEM_NX, FEM_NY, FEM_W, FEM_H, FEM_NU = 5, 10, 1.0, 2.0, 0.25


def write_fem(path: Path, labels, *, name: str, pattern: str = "homogeneous",
              material: str = "dem", peak: float = 1.5, e_peak: float = 0.02, n: int = 17,
              weak: str | None = None, wall_per_step: float = 1.0,
              dem_per_step: float = 1.0e6, iterations: int = 3,
              loss: tuple[int, int] | None = None, status: str = "completed",
              scheme: str = "implicit", rows: int | None = None,
              initial_dem_steps: float = 0.0, width: float = FEM_W, nx: int = FEM_NX,
              ny: int = FEM_NY, band_angle: float | None = None,
              regularisation: dict | None = None) -> Path:
    """A fem_biaxial.h5 written with FemWriter, without running anything: a 5 x 10 mesh whose
    element e carries ``labels[e]`` (a single string: every element), q/σ0 of
    :func:`synthetic_run`, an affine deformation, a deviatoric strain growing with ε_a (4× in
    the elements of label ``weak``), constant per-step costs, and Rice's indicator
    positive everywhere except, with ``loss=(row, gauss_point)``, -1 at that point from that
    row on. The stored config names ``material.kind`` (what the Fig. 6 matching reads) and
    ``fem.scheme``. ``rows``: only the first so many rows written (a run stopped early; give
    a ``status`` other than completed); ``initial_dem_steps``: the initial row's cost (an
    implicit run's first tangent); ``width``, ``nx``, ``ny``: the specimen's width and mesh;
    ``band_angle``: a band of 6× the deviatoric strain (above the weak elements' 4×) through
    the specimen's centre at that angle (degrees from the horizontal), the Gauss points within
    one element of its line (more than a tenth of all: the top decile lies in it);
    ``regularisation``: the stored ``fem.regularisation`` (no gp_sg_* fields written)."""
    from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh
    from femdem_cli.io.fem_file import FemWriter

    mesh = rectangle_mesh(width, FEM_H, nx, ny)
    ne = mesh.n_elements
    labels = np.array([labels] * ne if isinstance(labels, str) else list(labels), dtype=object)
    roles = sorted(set(labels) - {weak}) + ([weak] if weak in set(labels) else [])  # [strong, weak]
    config = {"name": name, "pattern": {"kind": pattern, "labels": roles},
              "material": {"kind": material},
              "mesh": {"width": width, "height": FEM_H, "nx": nx, "ny": ny},
              "fem": {"scheme": scheme, "max_iterations": 25, "min_step": 5.0e-5,
                      "max_step": 2.0e-3}}
    if regularisation is not None:
        config["fem"]["regularisation"] = regularisation
    import yaml

    w = FemWriter(path, yaml.safe_dump(config, sort_keys=False), nodes=mesh.nodes,
                  elements=mesh.elements, gauss_points=gauss_point_coordinates(mesh),
                  element_rev=labels)
    curves, _ = synthetic_run(peak, e_peak, n=n)
    ea = curves["axial_strain"]
    max_strain = float(ea[-1])
    weak = np.repeat(labels == weak, 4)
    gauss = gauss_point_coordinates(mesh)
    boost = np.where(weak, 4.0, 1.0)
    if band_angle is not None:
        a = np.deg2rad(band_angle)
        dist = np.abs((gauss[:, 0] - width / 2) * np.sin(a) - (gauss[:, 1] - FEM_H / 2) * np.cos(a))
        boost = np.where(dist <= min(width / nx, FEM_H / ny), 6.0, boost)
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    for k in range(n if rows is None else rows):
        first = k == 0
        u = np.column_stack([FEM_NU * ea[k] * (x - width / 2), -ea[k] * y])
        dev = ea[k] * boost
        loc = np.full(4 * ne, 1.0e4 * (1.0 - 0.5 * ea[k] / max_strain))
        if loss is not None and k >= loss[0]:
            loc[loss[1]] = -1.0
        w.append({"axial_strain": ea[k], "q_over_p": curves["q_over_p"][k],
                  "volumetric_strain": curves["volumetric_strain"][k],
                  "iterations": 0 if first else iterations,
                  "step_size": 0.0 if first else max_strain * FEM_H / (n - 1),
                  "wall_time": 0.0 if first else wall_per_step,
                  "dem_steps": initial_dem_steps if first else dem_per_step},
                 {"displacement": u, "gp_stress": np.zeros((4 * ne, 2, 2)), "gp_dev_strain": dev,
                  "gp_cn": np.full(4 * ne, 4.0), "gp_localisation": loc}, {})
    w.finish(status, "" if status == "completed" else "stopped for the test")
    return path


@pytest.fixture
def make_fem():
    """``make_fem(path, labels, name=..., ...)``: a synthetic fem_biaxial.h5 (see write_fem)."""
    return write_fem


# ------------------------------------------------------------------------ synthetic sweep.h5
# (name, overrides, status, cause, dem_steps, wall_time, peak q/σ0): the reference first, a
# 2 x 2 grid over dem.IN x dem.LE with one Newton failure, and an explicit run that crashed
# before it had a cost (dem.LE left at the base value)
SWEEP_RUNS = [
    ("IN=0.0001,LE=4", {"dem.IN": 1.0e-4, "dem.LE": 4}, "completed", "", 8.0e9, 100.0, 1.50),
    ("IN=0.0001,LE=2", {"dem.IN": 1.0e-4, "dem.LE": 2}, "completed", "", 6.0e9, 81.0, 1.47),
    ("IN=0.001,LE=4", {"dem.IN": 1.0e-3, "dem.LE": 4}, "completed", "", 2.0e9, 30.0, 1.35),
    ("IN=0.001,LE=2", {"dem.IN": 1.0e-3, "dem.LE": 2}, "min_step_reached",
     "step size 4.9e-05 below fem.min_step 5e-05: Newton did not converge in 25 iterations "
     "(error growing)", 1.0e9, 12.0, 1.20),
    ("coarse", {"dem.IN": 1.0e-2}, "error", "FloatingPointError: overflow in the contact forces",
     math.nan, 0.5, math.nan),
]


def write_sweep(path: Path, runs=SWEEP_RUNS, keys=("dem.IN", "dem.LE"),
                experiment: str = "fem-biaxial") -> dict:
    """A sweep.h5 laid out as io/sweep_file describes (the reference: the first run). Curves
    are :func:`synthetic_run` shapes of each run's peak; a failed run's curve stops at 3/4 of
    the reference's strain; a run without a peak has none. Errors and the Pareto front come
    from sweep_metrics, as the runner computes them. Returns {name: summary row}."""
    import yaml

    from femdem_cli.io.sweep_metrics import curve_error, pareto_front
    from femdem_cli.io import sweep_file
    from femdem_cli.io.h5 import create

    finished_status = "completed"
    records = {}
    for i, (name, over, status, cause, dem, wall, peak) in enumerate(runs):
        if math.isnan(peak):
            ea = q = np.zeros(0)
        else:
            c, _ = synthetic_run(peak, 0.02, n=81)
            keep = len(c["axial_strain"]) if status == finished_status else 61
            ea, q = c["axial_strain"][:keep], c["q_over_p"][:keep]
        records[name] = {"index": i, "overrides": yaml.safe_dump(over, sort_keys=False),
                         "status": status, "cause": cause, "finished": status == finished_status,
                         "wall_time": wall, "dem_steps": dem, "iterations": 40 + i,
                         "step_cuts": 0 if status == finished_status else 3,
                         "peak_q": float(q.max()) if len(q) else math.nan,
                         "reached_strain": float(ea.max()) if len(ea) else math.nan,
                         "result": f"sweep.runs/{i:03d}.h5", "axial_strain": ea, "q_over_p": q}
    ref = records[runs[0][0]]
    rows = []
    for name, rec in records.items():
        if rec["finished"]:
            rms, pk, common = curve_error(ref["axial_strain"], ref["q_over_p"],
                                          rec["axial_strain"], rec["q_over_p"])
        else:
            rms = pk = common = math.nan
        rows.append({"name": name, "status": rec["status"], "cause": rec["cause"],
                     "reference": name == runs[0][0], "wall_time": rec["wall_time"],
                     "dem_steps": rec["dem_steps"], "iterations": rec["iterations"],
                     "step_cuts": rec["step_cuts"], "error_rms": rms, "error_peak": pk,
                     "pareto": False, "peak_q": rec["peak_q"],
                     "reached_strain": rec["reached_strain"], "common_strain": common})
    front = pareto_front([r["dem_steps"] for r in rows], [r["error_rms"] for r in rows],
                         [records[r["name"]]["finished"] for r in rows])
    for r, on in zip(rows, front):
        r["pareto"] = bool(on)
    config = yaml.safe_dump({"name": path.stem, "experiment": experiment})
    with create(path) as f:
        write_provenance(f, "sweep", config, status="completed")
        f.attrs["experiment"] = experiment
        f.attrs["reference"] = runs[0][0]
        f.attrs["keys"] = yaml.safe_dump(list(keys))
        for name, rec in records.items():
            sweep_file.write_run(f, name, rec)
        sweep_file.write_summary(f, rows)
    return {r["name"]: r for r in rows}


@pytest.fixture
def make_sweep():
    """``make_sweep(path, runs=SWEEP_RUNS, keys=..., experiment=...)``: see write_sweep."""
    return write_sweep


def clipped_texts(fig) -> list[str]:
    """Titles, suptitles, axis labels and legend entries of ``fig`` (and its subfigures) that
    reach past the figure's edges once drawn (1 px slack): what a reader would see cut."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    figs = [fig, *fig.subfigs]
    texts = [f._suptitle for f in figs if f._suptitle is not None]
    texts += [t for f in figs for leg in f.legends for t in leg.get_texts()]
    for ax in fig.axes:
        texts += [ax.title, ax.xaxis.label, ax.yaxis.label]
        if ax.get_legend() is not None:
            texts += ax.get_legend().get_texts()
    box = fig.bbox
    out = []
    for t in texts:
        if not t.get_visible() or not t.get_text():
            continue
        e = t.get_window_extent(renderer)
        if e.x0 < box.x0 - 1 or e.x1 > box.x1 + 1 or e.y0 < box.y0 - 1 or e.y1 > box.y1 + 1:
            out.append(t.get_text())
    return out
