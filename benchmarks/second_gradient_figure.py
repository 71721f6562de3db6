"""The mesh study with and without the second gradient on one figure, and the targets' table.

Reads two output folders of ``benchmarks/mesh_study.py`` (the same meshes, one run without
``--regularisation``, one with it), measures each result as that script does
(``mesh_study.measure``: ``femdem plot``'s band measure, the curves, the dissipated energy) and
draws: the ε_d excess profiles across the band (last row) of every mesh, with and without; the
band width against the element size, both; the load curves, both. Prints the table and the
issue's targets: the width's spread over the three finest meshes (±10 %), the largest gap
between the post-peak curves of the two finest (2 % of the peak), the post-peak dissipated
energy's spread over the two finest (5 %).

Usage::

    python benchmarks/second_gradient_figure.py --none DIR --sg DIR --label "D = 0.06, r = 1000"
                                                [--figure docs/figures/mesh_study.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import mesh_study as ms  # noqa: E402
import yaml  # noqa: E402


def runs(folder: Path, reg: dict | None) -> list[tuple[dict, dict]]:
    out = []
    for path in sorted(folder.glob("fem_mesh_*x*.h5"), key=lambda p: int(p.stem.split("_")[-1]
                                                                         .split("x")[0])):
        nx, ny = (int(v) for v in path.stem.split("_")[-1].split("x"))
        cfg = ms.config(nx, ny, reg, ms.MAX_STRAIN)
        out.append(ms.measure(cfg, path))
    return out


def curve_gap(a: dict, b: dict) -> float:
    """max |q_a − q_b| past the later peak, over the common strain range, / the larger peak."""
    ea, qa, eb, qb = a["axial_strain"], a["q_over_p"], b["axial_strain"], b["q_over_p"]
    lo = max(ea[np.argmax(qa)], eb[np.argmax(qb)])
    hi = min(ea[-1], eb[-1])
    grid = np.linspace(lo, hi, 400)
    return float(np.max(np.abs(np.interp(grid, ea, qa) - np.interp(grid, eb, qb)))
                 / max(qa.max(), qb.max()))


def spread(values) -> float:
    v = np.asarray(values, dtype=float)
    return float((v.max() - v.min()) / v.mean())


def targets(name: str, res: list[tuple[dict, dict]]) -> None:
    rows = [r for r, _ in res]
    print(f"\n{name}:")
    print("| mesh | h | width | width (elements) | incl. ° | through weak | peak q/σ0 | end q/σ0 "
          "| dissipated after peak | status |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['mesh']} | {r['element_size']:.4g} | {r['width']:.4g} | "
              f"{r['width_elements']:.3g} | {r['inclination_deg']:.1f} | "
              f"{'yes' if r['through_weak'] else 'no'} | {r['peak_q_over_p']:.4g} | "
              f"{r['end_q_over_p']:.4g} | {r['dissipated_post_peak']:.4g} | {r['status']} |")
    if len(rows) >= 4:
        fine = rows[-3:]
        print(f"width spread over {', '.join(r['mesh'] for r in fine)}: "
              f"±{50 * spread([r['width'] for r in fine]):.1f} % (target ±10 %)")
        print(f"post-peak curves {rows[-2]['mesh']} vs {rows[-1]['mesh']}: "
              f"{100 * curve_gap(res[-2][1], res[-1][1]):.2f} % of the peak (target 2 %)")
        print(f"dissipated after the peak, {rows[-2]['mesh']} vs {rows[-1]['mesh']}: "
              f"{100 * spread([r['dissipated_post_peak'] for r in rows[-2:]]):.1f} % "
              "(target 5 %)")


def figure(none, sg, path: Path, label: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(19, 4.6))
    colours = ["C0", "C1", "C2", "C3", "C4"]
    for res, ls, name in ((none, ":", "none"), (sg, "-", "second gradient")):
        for i, (r, c) in enumerate(res):
            lab = f"{r['mesh']} {name}"
            if "profile" in c:
                d, p = c["profile"]
                a = ax[0] if name == "none" else ax[1]
                a.plot(d, p / p.max(), ls, marker=".", color=colours[i], label=lab)
            ax[3].plot(100 * c["axial_strain"], c["q_over_p"], ls, color=colours[i], label=lab)
        h = np.array([r["element_size"] for r, _ in res])
        w = np.array([r["width"] for r, _ in res])
        ax[2].loglog(h, w, "s:" if name == "none" else "o-", label=name)
    for a, t in ((ax[0], "without"), (ax[1], f"with the second gradient ({label})")):
        a.set(xlabel="distance from the band's line (specimen units)",
              ylabel="ε_d excess / its maximum", xlim=(-0.45, 0.45),
              title=f"profile across the band, {t}")
        a.axhline(0.5, color="0.6", lw=0.8, ls=":")
    hh = np.array([0.02, 0.25])
    ax[2].loglog(hh, hh, color="0.5", ls="--", lw=0.8, label="1 element")
    ax[2].set(xlabel="element size h (specimen units)", ylabel="band width, FWHM (specimen units)",
              title="band width against the element size")
    ax[3].set(xlabel="axial strain (%)", ylabel="q / σ0", title="load curves")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"figure: {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--none", type=Path, required=True)
    ap.add_argument("--sg", type=Path, required=True)
    ap.add_argument("--reg", default="{kind: second_gradient, D: 0.06, r: 1000.0}")
    ap.add_argument("--label", default="D = 0.06, r = 1000")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "mesh_study.png")
    a = ap.parse_args(argv)
    none = runs(a.none, None)
    sg = runs(a.sg, yaml.safe_load(a.reg))
    targets("without regularisation", none)
    targets(f"with the second gradient ({a.label})", sg)
    figure(none, sg, a.figure, a.label)


if __name__ == "__main__":
    main()
