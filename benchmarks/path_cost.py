"""Where an explicit FEM×DEM run's DEM work goes, by time scale: its particle-steps against the
least work that strains every REV along its recorded row-to-row path (the *row path*), and that
against the least that strains it to its net strain in one go (the *net*), before and past
the peak.

Each cost is the explicit call's own rule (``experiments/bench_localised.call_strain``, as
``dem/resident.py`` paces a call: the major compressive strain of sym(Δh), or its major
extension over the allowance, over rate × dt DEM steps), summed over the Gauss points with
their REV's grains (the bench's net floor is the same sum over the net strain).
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


def path_cost(path: Path) -> dict:
    import yaml

    from femdem_cli.experiments.bench_localised import (call_strain, displacement_gradients,
                                                        particle_steps_per_strain)
    from femdem_cli.fem.mesh import rectangle_mesh
    from femdem_cli.io.fem_file import read_fem
    from femdem_cli.io.revs_file import load_revs

    r = read_fem(path)
    cfg = yaml.safe_load(str(r.attrs["config"]))
    m = cfg["mesh"]
    mesh = rectangle_mesh(m["width"], m["height"], m["nx"], m["ny"])
    labels = np.array([str(x) for x in r.mesh["element_rev"]], dtype=object)
    loaded = load_revs(cfg["revs"], sorted(set(labels)))
    weight = particle_steps_per_strain({name: st for name, st, _, _ in loaded}, loaded[0][2],
                                       mesh, labels, cfg["dem"]["IN"])
    h = displacement_gradients(mesh, np.asarray(r.fields["displacement"]))   # (rows, ng, 2, 2)
    spent = np.asarray(r.steps["dem_steps"], float)   # per row (row 0: the initial state)
    peak = int(np.argmax(r.steps["q_over_p"]))
    macro = np.asarray(r.steps["macro_steps"], float)

    def cost(dh):
        return float((call_strain(dh) * weight).sum())

    out = {}
    for part, (lo, hi) in (("to_peak", (0, peak)), ("past_peak", (peak, len(h) - 1))):
        work = float(spent[lo + 1:hi + 1].sum())
        row_path = cost(np.diff(h[lo:hi + 1], axis=0))
        net = cost(h[hi] - h[lo])
        # the path sampled every w rows: how it shortens with the window tells the time
        # scale of the wandering (w in macro steps: the rows' mean macro steps × w)
        per_row = float(macro[lo + 1:hi + 1].mean()) if hi > lo else np.nan
        windows = {}
        w = 1
        while hi - lo >= 2 * w:
            k = np.r_[np.arange(lo, hi, w), hi]     # the last window ends at hi
            windows[round(w * per_row, 1)] = cost(np.diff(h[k], axis=0)) / net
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
