"""Where an explicit FEM×DEM run's DEM work goes, by time scale: its particle-steps against the
least work that strains every REV along its recorded row-to-row path (the *row path*), and that
against the least that strains it to its net strain in one go (the *net*), before and past
the peak.

Each cost is the explicit call's own rule (``dem/resident.py``: a call of strain increment
Δh takes the major compressive strain of sym(Δh), or its major extension over the
allowance, over rate × dt DEM steps), summed over the Gauss points with their REV's grains.
So DEM work / row path > 1 is wandering (changes of direction, reversals) between
consecutive rows, row path / net > 1 wandering across rows; the path sampled every 1, 2, 4, …
rows says at which time scale it shortens (a run written with a small ``row_every`` resolves
a few macro steps). The REVs come from
the run's own ``revs`` file.

    python benchmarks/path_cost.py RESULT.h5 [RESULT.h5 ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def increment_cost(dh: np.ndarray) -> np.ndarray:
    """The call's strain measure of increments dh (..., 2, 2)."""
    from femdem_cli.dem.resident import EXTENSION_ALLOWANCE
    lam = np.linalg.eigvalsh(0.5 * (dh + np.swapaxes(dh, -1, -2)))
    return np.maximum(np.maximum(-lam[..., 0], lam[..., 1] / EXTENSION_ALLOWANCE), 0.0)


def path_cost(path: Path) -> dict:
    import yaml

    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step
    from femdem_cli.fem.assembly import step_geometry
    from femdem_cli.fem.mesh import element_of_gauss_point, rectangle_mesh
    from femdem_cli.io.fem_file import read_fem
    from femdem_cli.io.revs_file import load_revs

    r = read_fem(path)
    cfg = yaml.safe_load(str(r.attrs["config"]))
    m = cfg["mesh"]
    mesh = rectangle_mesh(m["width"], m["height"], m["nx"], m["ny"])
    labels = np.array([str(x) for x in r.mesh["element_rev"]], dtype=object)
    gp_labels = labels[element_of_gauss_point(mesh)]
    weight = np.zeros(len(gp_labels))                 # DEM particle-steps per unit strain
    for name, st, mat, _ in load_revs(cfg["revs"], sorted(set(labels))):
        rate = inertial_rate(cfg["dem"]["IN"], st.mean_diameter(), mat.density, mat.pressure)
        weight[gp_labels == name] = st.n / (rate * time_step(st.radius, mat))
    geo = step_geometry(mesh.nodes, mesh.elements)
    u = np.asarray(r.fields["displacement"])          # (rows, nn, 2)
    h = np.einsum("reai,egaj->regij", u[:, mesh.elements], geo.grad_n).reshape(len(u), -1, 2, 2)
    spent = np.asarray(r.steps["dem_steps"], float)   # per row (row 0: the initial state)
    peak = int(np.argmax(r.steps["q_over_p"]))
    macro = np.asarray(r.steps["macro_steps"], float)
    out = {}
    for part, (lo, hi) in (("to_peak", (0, peak)), ("past_peak", (peak, len(u) - 1))):
        work = float(spent[lo + 1:hi + 1].sum())
        row_path = float((increment_cost(np.diff(h[lo:hi + 1], axis=0)) * weight).sum())
        net = float((increment_cost(h[hi] - h[lo]) * weight).sum())
        # the path sampled every w rows: how it shortens with the window tells the time
        # scale of the wandering (w in macro steps: the rows' mean macro steps × w)
        per_row = float(macro[lo + 1:hi + 1].mean()) if hi > lo else np.nan
        windows = {}
        w = 1
        while hi - lo >= 2 * w:
            k = np.r_[np.arange(lo, hi, w), hi]     # the last window ends at hi
            windows[round(w * per_row, 1)] = float(
                (increment_cost(np.diff(h[k], axis=0)) * weight).sum()) / net
            w *= 2
        out[part] = {"work_over_row_path": work / row_path, "row_path_over_net": row_path / net,
                     "work_over_net": work / net, "path_over_net_by_window": windows}
    return out


def main(argv=None) -> None:
    for p in argv if argv is not None else sys.argv[1:]:
        for part, v in path_cost(Path(p)).items():
            print(f"{Path(p).name} {part}: DEM work / row path {v['work_over_row_path']:.3f}, "
                  f"row path / net {v['row_path_over_net']:.3f}, DEM work / net "
                  f"{v['work_over_net']:.3f}")
            print("   path / net sampled every N macro steps: " + ", ".join(
                f"{n:g}: {x:.3f}" for n, x in v["path_over_net_by_window"].items()))


if __name__ == "__main__":
    main()
