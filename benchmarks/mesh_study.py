"""Mesh study of the softening verification law (issue 28, item 3): does the shear band's width
follow the element size?

    python benchmarks/mesh_study.py --out DIR [--meshes 5x10,10x20,20x40,40x80]
                                    [--regularisation YAML-snippet] [--figure PNG]

One biaxial run per mesh through the normal runner (``run_fem_biaxial``: one
``DIR/fem_mesh_<nx>x<ny>.h5`` each, resumable, with its XDMF), smooth platens, the softening
law (``material.kind: softening_plasticity``) and one weak element at the same physical place
on every mesh (``material.weak.at``), then per mesh:

* the band of the last row, measured as ``femdem plot`` measures it (``analysis/run_bands``:
  FWHM of the ε_d excess across the fitted line, its inclination), its width in elements and in
  specimen units (× the element size), and whether it crosses the weak element;
* the load–displacement curve (deviatoric platen force F_q = F − σ0·w_top against the platens'
  approach δ) and its peak;
* the energy dissipated: globally, D(δ) = ∫ F_q dδ − F_q²/(2k) (the work of the deviatoric
  load less the elastic energy it stores, k the specimen's initial stiffness: the off-band
  material unloads elastically; σ0 does no net work on the isochoric plastic flow), after the
  peak D(end) − D(peak); and from the law's final state, Σ dV ∫σ_y dκ (all of it) and its share
  above the residual plateau (the softening energy, what a band width scales);
* the row diagnostics of quasi-statics (EF, kinetic_ratio after the ramp, the file's verdict).

Writes DIR/summary.json, DIR/summary.csv, DIR/summary.md (the table) and a figure (q/σ0 curves, the ε_d excess profile
across the band, the width against the element size).

``--regularisation`` takes a YAML mapping (e.g. ``"{kind: second_gradient, D: 0.05}"``) and
puts it under the configs' ``fem.regularisation``: the option another branch adds; without it
the key is left out, so the configs are those of today's code.

The numerics (chosen, measured: docs/fem.md, "Softening verification law"): explicit scheme,
transit_strain 2e-4 (the peak is at 0.225 % of strain, 11 transits in; 40 × 80 breaks the
kinetic-ratio threshold at its snap-back, the others stay quasi-static), the default damping 0.7
and safety 0.5, rows every 2.5e-4 of strain to 1 %.
"""

from __future__ import annotations

import os

# the runs are serial numpy over up to 12 800 points on a shared machine: a threaded BLAS
# spins its threads against the other jobs (measured: 5 ms for one norm of a 26 000-vector)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from femdem_cli.analysis import bands, run_bands  # noqa: E402
from femdem_cli.config.base import validate  # noqa: E402
from femdem_cli.config.fem_biaxial import FemBiaxialConfig  # noqa: E402
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial, yield_factors  # noqa: E402
from femdem_cli.fem.softening import SofteningPlasticity  # noqa: E402
from femdem_cli.io.fem_file import read_checkpoint, read_fem  # noqa: E402

MESHES = "5x10,10x20,20x40,40x80"
# E/σ0 = 1000, ν = 0.3: yield at 0.2 % of strain. σ_y0 = 2σ0 softening at S = 40 to σ_res =
# σ0 (κ_r = 0.025); weak element: the curve × 0.9, at the centre of the specimen (the point is
# inside one element of each of the nested meshes).
MATERIAL = {"kind": "softening_plasticity", "E": 1000.0, "nu": 0.3, "yield_stress": 2.0,
            "softening_modulus": 40.0, "residual_yield_stress": 1.0,
            "weak": {"at": [0.505, 1.005], "factor": 0.9}}
EXPLICIT = {"transit_strain": 2.0e-4, "ramp_transits": 10.0, "damping": 0.7, "safety": 0.5,
            "row_every": 2.5e-4}
MAX_STRAIN = 0.01
RAMP_STRAIN = 0.5 * EXPLICIT["transit_strain"] * EXPLICIT["ramp_transits"]


def config(nx: int, ny: int, regularisation: dict | None, max_strain: float) -> FemBiaxialConfig:
    fem = {"scheme": "explicit", "explicit": dict(EXPLICIT), "checkpoint_every": 600.0}
    if regularisation is not None:
        fem["regularisation"] = regularisation
    data = {"name": f"mesh_{nx}x{ny}", "mesh": {"width": 1.0, "height": 2.0, "nx": nx, "ny": ny},
            "pattern": {"kind": "homogeneous", "labels": ["soft"]},
            "material": dict(MATERIAL),
            "loading": {"confining_pressure": 1.0, "max_axial_strain": max_strain,
                        "platens": "smooth"},
            "fem": fem, "executor": {"kind": "serial", "workers": 1}}
    return validate(FemBiaxialConfig, data, "mesh_study")


def law_of(cfg: FemBiaxialConfig) -> SofteningPlasticity:
    m = cfg.material
    return SofteningPlasticity(m.E, m.nu, m.yield_stress, m.softening_modulus,
                               m.residual_yield_stress)


def energies(cfg: FemBiaxialConfig, result, checkpoint: dict) -> dict:
    """The dissipated energies (per unit thickness) of one run (see the module)."""
    s0 = cfg.loading.confining_pressure
    ea = np.asarray(result.steps["axial_strain"], float)
    q = np.asarray(result.steps["q_over_p"], float)
    F = np.asarray(result.steps["top_force"], float)
    d = ea * cfg.mesh.height
    fq = F * q / (1.0 + q)                      # F − σ0 w_top, w_top = F/(σ0 (1 + q))
    elastic = (d > 0) & (d <= 0.5 * d[np.argmax(q)])
    k = float(np.sum(fq[elastic] * d[elastic]) / np.sum(d[elastic] ** 2))   # fit through 0
    work = np.concatenate([[0.0], np.cumsum(0.5 * (fq[1:] + fq[:-1]) * np.diff(d))])
    dis = work - fq ** 2 / (2 * k)
    ip = int(np.argmax(q))
    law = law_of(cfg)
    kappa = np.asarray(checkpoint["state/kappa"], float)
    f = np.asarray(checkpoint["state/yield_factor"], float)
    dv = cfg.mesh.width * cfg.mesh.height / len(kappa)          # uniform mesh, 4 points each
    total = float(np.sum(law.dissipated(kappa, f)) * dv)
    plateau = float(np.sum(f * law.residual_yield_stress * kappa) * dv)
    return {"stiffness": k, "dissipated_post_peak": float(dis[-1] - dis[ip]),
            "dissipated_global": float(dis[-1]), "dissipated_law": total,
            "softening_energy": total - plateau, "s0": s0, "fq": fq, "d": d}


def profile(x: np.ndarray, dev: np.ndarray, band: bands.Band, h: float):
    """(distance bins, mean ε_d excess) across the band's line, bins h/2, within a band's
    length of its centre (the same binning as the FWHM of ``analysis/bands``)."""
    a = np.deg2rad(band.inclination)
    normal = np.array([-np.sin(a), np.cos(a)])
    along = (x - band.point) @ np.array([np.cos(a), np.sin(a)])
    dist = (x - band.point) @ normal
    excess = np.clip(dev - np.median(dev), 0.0, None)
    keep = (np.abs(along) < 0.4) & (np.abs(dist) < 0.5)
    b = np.floor(dist[keep] / (0.5 * h)).astype(int)
    b0 = b.min()
    sums = np.bincount(b - b0, weights=excess[keep])
    counts = np.bincount(b - b0)
    ok = counts > 0
    centres = (np.arange(len(sums)) + b0 + 0.5) * 0.5 * h
    return centres[ok], sums[ok] / counts[ok]


def measure(cfg: FemBiaxialConfig, out: Path) -> dict:
    r = read_fem(out)
    k = len(np.asarray(r.steps["axial_strain"])) - 1
    x = run_bands.gauss_coordinates(r, k)
    dev = np.asarray(r.fields["gp_dev_strain"][k], float)
    h = run_bands.element_size(r)
    band = run_bands.measure_row(r, k)
    weak = yield_factors(cfg) < 1.0
    en = energies(cfg, r, read_checkpoint(out))
    ea = np.asarray(r.steps["axial_strain"], float)
    q = np.asarray(r.steps["q_over_p"], float)
    judged = ea > RAMP_STRAIN
    ef = np.asarray(r.steps["EF"], float)[judged]
    kr = np.asarray(r.steps["kinetic_ratio"], float)[judged]
    row = {"mesh": f"{cfg.mesh.nx}x{cfg.mesh.ny}", "element_size": h,
           "axial_strain": float(ea[-1]), "status": str(r.status),
           "localised": bool(band.localised), "width_elements": float(band.width),
           "width": float(band.width * h), "width_over_height": float(band.width * h / cfg.mesh.height),
           "inclination_deg": float(band.inclination),
           "through_weak": bool(np.any(band.on_line & weak)),
           "peak_q_over_p": float(q.max()), "peak_strain": float(ea[np.argmax(q)]),
           "end_q_over_p": float(q[-1]),
           "dissipated_post_peak": en["dissipated_post_peak"],
           "dissipated_global": en["dissipated_global"],
           "dissipated_law": en["dissipated_law"], "softening_energy": en["softening_energy"],
           "max_EF": float(ef.max()) if ef.size else float("nan"),
           "max_kinetic_ratio": float(kr.max()) if kr.size else float("nan"),
           "quasi_static": bool(r.attrs.get("quasi_static", False)),
           "macro_steps": int(np.sum(np.asarray(r.steps["macro_steps"]))),
           "wall_time_s": float(r.attrs.get("wall_time_total", float("nan")))}
    curves = {"axial_strain": ea, "q_over_p": q, "fq": en["fq"], "d": en["d"], "field": (x, dev)}
    if band.localised:
        curves["profile"] = profile(x, dev, band, h)
    return row, curves


def figure(rows: list[dict], curves: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(rows)
    fig = plt.figure(figsize=(15, 9.5))
    grid = fig.add_gridspec(2, max(3, n), height_ratios=[1, 1.25])
    ax = [fig.add_subplot(grid[0, i]) for i in range(3)]
    for i, (row, c) in enumerate(zip(rows, curves)):     # the bands themselves, last row
        a = fig.add_subplot(grid[1, i])
        nx, ny = (int(v) for v in row["mesh"].split("x"))
        el = c["field"][1].reshape(ny, nx, 4).mean(axis=2)         # element means, e = iy nx + ix
        im = a.imshow(el, origin="lower", extent=(0, 1, 0, 2), cmap="viridis",
                      vmax=np.quantile(el, 0.995))
        fig.colorbar(im, ax=a, fraction=0.08, shrink=0.8)
        a.set_title(f"ε_d at {100 * row['axial_strain']:.3g} %: {row['mesh']}", fontsize=9)
        a.set_xticks([0, 0.5, 1])
    for row, c in zip(rows, curves):
        lab = f"{row['mesh']} (h = {row['element_size']:.3g})"
        ax[0].plot(100 * c["axial_strain"], c["q_over_p"], label=lab)
        if "profile" in c:
            dist, ex = c["profile"]
            ax[1].plot(dist, ex / ex.max(), marker=".", label=lab)
    ax[0].set(xlabel="axial strain (%)", ylabel="q / σ0", title="load–displacement")
    ax[1].set(xlabel="distance from the band's line (specimen units)",
              ylabel="ε_d excess / its maximum", title="ε_d profile across the band (last row)",
              xlim=(-0.4, 0.4))
    ax[1].axhline(0.5, color="0.6", lw=0.8, ls=":")
    h = np.array([r["element_size"] for r in rows])
    w = np.array([r["width"] for r in rows])
    ax[2].loglog(h, w, "o-", label="measured FWHM")
    hh = np.array([h.min() * 0.8, h.max() * 1.25])
    for m, ls in ((1, "--"), (2, ":")):
        ax[2].loglog(hh, m * hh, color="0.5", ls=ls, label=f"{m} element{'s' if m > 1 else ''}")
    ax[2].set(xlabel="element size h (specimen units)", ylabel="band width (specimen units)",
              title="band width (FWHM) against element size")
    ax[2].set_xticks(h, [f"{v:.3g}" for v in h])
    ax[2].set_xticks([], minor=True)
    ax[2].set_yticks(w, [f"{v:.3g}" for v in w])
    ax[2].set_yticks([], minor=True)
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(rows: list[dict]) -> str:
    """The study's rows as a markdown table (docs/fem.md)."""
    head = ("| mesh | h | width (specimen units) | width / H | width (elements) | inclination (°) "
            "| through weak | peak q/σ0 (at ε_a) | q/σ0 at the end | dissipated after the peak "
            "| softening energy (law) | max EF, kinetic ratio | macro steps, run time |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {r['mesh']} | {r['element_size']:.4g} | {r['width']:.4g} | {r['width_over_height']:.4g} "
        f"| {r['width_elements']:.3g} | {r['inclination_deg']:.1f} | {'yes' if r['through_weak'] else 'no'} "
        f"| {r['peak_q_over_p']:.4g} ({100 * r['peak_strain']:.3g} %) | {r['end_q_over_p']:.4g} "
        f"| {r['dissipated_post_peak']:.4g} | {r['softening_energy']:.4g} "
        f"| {r['max_EF']:.2g}, {r['max_kinetic_ratio']:.2g} | {r['macro_steps']}, {r['wall_time_s']:.0f} s |\n"
        for r in rows)
    return head + body


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--meshes", default=MESHES)
    ap.add_argument("--regularisation", default=None,
                    help="YAML mapping put under fem.regularisation (absent: none)")
    ap.add_argument("--max-strain", type=float, default=MAX_STRAIN)
    ap.add_argument("--figure", type=Path, default=None,
                    help="default docs/figures/mesh_study_{unregularised,regularised}.png")
    ap.add_argument("--resume", action="store_true", help="continue or keep finished runs")
    ap.add_argument("--measure-only", action="store_true",
                    help="measure the results already in --out, run nothing")
    args = ap.parse_args(argv)
    reg = None
    if args.regularisation is not None:
        reg = yaml.safe_load(args.regularisation)
        if not isinstance(reg, dict):
            ap.error("--regularisation must be a YAML mapping")
    meshes = [tuple(int(v) for v in m.split("x")) for m in args.meshes.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    rows, curves = [], []
    for nx, ny in meshes:
        cfg = config(nx, ny, reg, args.max_strain)
        out = args.out / f"fem_{cfg.name}.h5"
        t0 = time.perf_counter()
        if args.measure_only:
            status = "measured"
        else:
            status = run_fem_biaxial(cfg, out, overwrite=not args.resume,
                                     resume=args.resume and out.exists())
        row, c = measure(cfg, out)
        row["run_s"] = time.perf_counter() - t0
        rows.append(row)
        curves.append(c)
        print(f"{row['mesh']}: {status}, {row['run_s']:.0f} s, width {row['width']:.4g} "
              f"({row['width_elements']:.3g} elements), inclination {row['inclination_deg']:.1f}, "
              f"peak {row['peak_q_over_p']:.4g}, dissipated after the peak "
              f"{row['dissipated_post_peak']:.4g}", flush=True)
    meta = {"material": MATERIAL, "explicit": EXPLICIT, "max_strain": args.max_strain,
            "regularisation": reg}
    (args.out / "summary.json").write_text(json.dumps({"config": meta, "meshes": rows}, indent=1))
    with open(args.out / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (args.out / "summary.md").write_text(table(rows))
    name = "regularised" if reg is not None else "unregularised"
    fig = args.figure or ROOT / "docs" / "figures" / f"mesh_study_{name}.png"
    figure(rows, curves, fig, f"Softening law, biaxial, smooth platens, one weak element: {name}"
           + ("" if reg is None else f" {reg}"))
    print(f"-> {args.out / 'summary.json'}, {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
