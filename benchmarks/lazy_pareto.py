"""Lazy REVs, cost against error: the localised specimen of ``femdem bench``
(``experiments/bench_localised.py``: 4 × 8, one loose REV among dense ones, 100-disk REVs,
to 3 %) run without lazy REVs (the reference), once more with the transit strain moved by
1e-4 of itself (the chaos of the post-peak answer: how far any change moves the curve), and
with each threshold × check interval.

Per run: particle-steps over the floor (Σ over the Gauss points of a pure DEM test's loading
steps of their REV to the same strain), wall time, the RMS of q/p against the reference over
the reference's peak, the weak element's rank, the lazy share past the peak, the predictor
operators computed and the checks' largest error. Writes DIR/lazy_pareto.json and
DIR/lazy_pareto.png (cost against error, the Pareto front drawn).

    python benchmarks/lazy_pareto.py --out DIR [--thresholds 2.5e-5 1e-4 4e-4] [--checks 5 20]
        [--strain 0.03] [--disks 100] [--workers 2]
    python benchmarks/lazy_pareto.py --out DIR --plot-only     (redraw from DIR's JSON)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points (cost, error) that no other point beats in both, by cost."""
    order = sorted(range(len(points)), key=lambda i: points[i])
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--thresholds", type=float, nargs="+", default=[2.5e-5, 1e-4, 4e-4])
    ap.add_argument("--checks", type=int, nargs="+", default=[10])
    ap.add_argument("--strain", type=float, default=None)
    ap.add_argument("--disks", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--plot-only", action="store_true")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / "lazy_pareto.json"
    if a.plot_only:
        runs = json.loads(path.read_text())
    else:
        runs = measure(a, path)
    draw(runs, a.out / "lazy_pareto.png", a.disks)
    print(json.dumps([{k: r.get(k) for k in ("threshold", "check_every", "perturbed",
                                             "floor_ratio", "rms", "wall_s",
                                             "weak_element_rank")} for r in runs], indent=1))


def measure(a, path: Path) -> list[dict]:
    import femdem_cli.dem  # noqa: F401  (numba's settings first)
    from femdem_cli.coupling.lazy import LazyOptions
    from femdem_cli.experiments import bench_localised as bl
    from femdem_cli.fem.explicit import ExplicitOptions

    strain = bl.STRAIN if a.strain is None else a.strain

    class Log:
        def log(self, m):
            print(m, flush=True)

    revs, mat = bl.localised_revs(a.disks)
    ref = bl.localised_run(revs, mat, None, a.workers, strain=strain, reporter=Log())
    runs = [{"threshold": None, "check_every": None, "perturbed": False, **ref["summary"],
             "rms": 0.0}]
    moved = ExplicitOptions(transit_strain=ExplicitOptions().transit_strain * (1 + 1e-4))
    r = bl.localised_run(revs, mat, None, a.workers, strain=strain, options=moved,
                         reporter=Log())
    runs.append({"threshold": None, "check_every": None, "perturbed": True, **r["summary"],
                 "rms": bl.rms_against(r["rows"], ref["rows"])})
    for thr in a.thresholds:
        for k in a.checks:
            r = bl.localised_run(revs, mat, LazyOptions(threshold=thr, check_every=k),
                                 a.workers, strain=strain, reporter=Log())
            runs.append({"threshold": thr, "check_every": k, "perturbed": False,
                         **r["summary"], "rms": bl.rms_against(r["rows"], ref["rows"])})
            path.write_text(json.dumps(runs, indent=1))
    path.write_text(json.dumps(runs, indent=1))
    return runs


def draw(runs: list[dict], out: Path, disks: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lazy = [r for r in runs if r["threshold"] is not None]
    full = next(r for r in runs if r["threshold"] is None and not r.get("perturbed"))
    moved = [r for r in runs if r.get("perturbed")]
    pts = [(r["floor_ratio"], r["rms"]) for r in lazy]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.axvline(full["floor_ratio"], color="0.5", ls="--", label="full run (the reference)")
    for r in moved:
        ax.scatter(r["floor_ratio"], 100 * r["rms"], color="C3", marker="s",
                   label="full run, transit strain x (1 + 1e-4): the answer's own chaos")
        ax.axhline(100 * r["rms"], color="C3", lw=0.8, ls=":")
    for r in lazy:
        ax.scatter(r["floor_ratio"], 100 * r["rms"], color="C0")
        ax.annotate(f"{r['threshold']:.1e}, K={r['check_every']}",
                    (r["floor_ratio"], 100 * r["rms"]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    f = sorted(pts[i] for i in pareto(pts))
    ax.plot([p[0] for p in f], [100 * p[1] for p in f], color="C1",
            label="lazy runs' Pareto front")
    ax.set_xlabel("particle-steps / floor (Σ pure DEM tests to the same strain)")
    ax.set_ylabel("RMS of q/p against the full run (% of its peak)")
    strain = full.get("strain", 0.03)
    ax.set_title(f"lazy REVs (threshold, check interval K): 4 × 8, one loose REV, "
                 f"{disks}-disk REVs to {100 * strain:.3g} %", fontsize=8)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    main()
