"""Lazy REVs, cost against error: the localised specimen of ``femdem bench``
(``experiments/bench_localised.py``: 4 × 8, one loose REV among dense ones, 100-disk REVs,
to 3 %) run without lazy REVs (the reference) and with each threshold × check interval.

Per run: particle-steps over the floor (Σ over the Gauss points of a pure DEM test's loading
steps of their REV to the same strain), wall time, the RMS of q/p against the reference over
the reference's peak, the weak element's rank, the lazy share past the peak, the predictor
operators computed and the checks' largest error. Writes DIR/lazy_pareto.json and
DIR/lazy_pareto.png (cost against error, the Pareto front drawn).

    python benchmarks/lazy_pareto.py --out DIR [--thresholds 2.5e-5 1e-4 4e-4] [--checks 5 20]
        [--strain 0.03] [--disks 100] [--workers 2]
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
    import numpy as np

    import femdem_cli.dem  # noqa: F401  (numba's settings first)
    from femdem_cli.coupling.lazy import LazyOptions
    from femdem_cli.experiments import bench_localised as bl

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--thresholds", type=float, nargs="+", default=[2.5e-5, 1e-4, 4e-4])
    ap.add_argument("--checks", type=int, nargs="+", default=[5, 20])
    ap.add_argument("--strain", type=float, default=bl.STRAIN)
    ap.add_argument("--disks", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)

    class Log:
        def log(self, m):
            print(m, flush=True)

    revs, mat = bl.localised_revs(a.disks)
    ref = bl.localised_run(revs, mat, None, a.workers, strain=a.strain, reporter=Log())
    runs = [{"threshold": None, "check_every": None, **ref["summary"], "rms": 0.0}]
    for thr in a.thresholds:
        for k in a.checks:
            r = bl.localised_run(revs, mat, LazyOptions(threshold=thr, check_every=k),
                                 a.workers, strain=a.strain, reporter=Log())
            runs.append({"threshold": thr, "check_every": k, **r["summary"],
                         "rms": bl.rms_against(r["rows"], ref["rows"])})
            (a.out / "lazy_pareto.json").write_text(json.dumps(runs, indent=1))
    (a.out / "lazy_pareto.json").write_text(json.dumps(runs, indent=1))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [(r["floor_ratio"], r["rms"]) for r in runs]
    front = pareto(pts[1:])
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.axvline(runs[0]["floor_ratio"], color="0.5", ls="--", label="full run (reference)")
    for r in runs[1:]:
        ax.scatter(r["floor_ratio"], 100 * r["rms"], color="C0")
        ax.annotate(f"{r['threshold']:.1e}, K={r['check_every']}",
                    (r["floor_ratio"], 100 * r["rms"]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    f = sorted((pts[1:][i] for i in front))
    ax.plot([p[0] for p in f], [100 * p[1] for p in f], color="C1", label="Pareto front")
    ax.set_xlabel("particle-steps / floor (Σ pure DEM tests to the same strain)")
    ax.set_ylabel("RMS of q/p against the full run (% of its peak)")
    ax.set_title(f"lazy REVs: 4 × 8, one loose REV, {a.disks}-disk REVs to "
                 f"{100 * a.strain:g} %", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out / "lazy_pareto.png", dpi=120)
    print(json.dumps([{k: r[k] for k in ("threshold", "check_every", "floor_ratio", "rms",
                                         "wall_s", "weak_element_rank")} for r in runs],
                     indent=1))
    np.seterr(all="ignore")


if __name__ == "__main__":
    main()
