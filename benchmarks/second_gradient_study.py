"""Mesh study of the second-gradient regularisation with the softening verification law.

Biaxial test, smooth platens, J2 plasticity with linear softening (``fem/softening.py``), one
weakened element at the same physical place (the specimen's centre) on every mesh; meshes
5 × 10 to 40 × 80, each without and with ``fem.regularisation: second_gradient``; the implicit
scheme (exact tangent: no rate effects in the answer). Per run: the band's width in specimen
units (``analysis/bands.measure``, the measure ``femdem plot`` uses: FWHM of the ε_d excess
binned at h/2; and the same FWHM of the post-peak ε_d increment, interpolated between bins of
h/4, finer than the binned one), its inclination, the load curve, and the energy dissipated
after the peak (Σ_g ∫ σ_y dκ dV over the post-peak rows: J2 flow is isochoric, so this is the
plastic dissipation exactly, up to the trapezoid rule on κ between rows).

Closed form (docs/regularisation.md): across a shear band of the J2 law the 1D bar's analysis
holds with E → G and H → H_s = −G S/(3G − S), the shear tangent on loading, so the FWHM of the
rate profile is ``second_gradient_bar.closed_form(D, H_s, G)``.

Usage::

    python benchmarks/second_gradient_study.py --out /tmp/study run [--meshes 5 10 20 40] [--scheme explicit]
    python benchmarks/second_gradient_study.py --out /tmp/study report   # table + figure
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from second_gradient_bar import closed_form, half_max_width  # noqa: E402

from femdem_cli.analysis import bands  # noqa: E402
from femdem_cli.config.fem_biaxial import FemBiaxialConfig  # noqa: E402
from femdem_cli.experiments.fem_biaxial import build_simulation  # noqa: E402
from femdem_cli.fem.assembly import step_geometry  # noqa: E402
from femdem_cli.fem.mesh import gauss_point_coordinates  # noqa: E402

# the law, weak spot and strain of benchmarks/mesh_study.py (the unregularised study)
E, NU, SY, S, SR = 1000.0, 0.3, 2.0, 40.0, 1.0
WEAK = {"at": [0.505, 1.005], "factor": 0.9}
G = E / (2 * (1 + NU))
H_S = -G * S / (3 * G - S)          # shear tangent of the J2 law on loading
D, R = 0.06, 1000.0
STRAIN = 0.01
TRANSIT = 2e-4
# the implicit series' constants (docs/regularisation.md): a milder softening that the exact
# Newton follows past the peak on every mesh (with S = 40 it stops at its minimum step on
# 10 × 20 at 0.77 %, where the band's branches compete)
IMPLICIT_SERIES = {"S": 20.0, "D": 0.04, "WEAK": {"at": [0.5, 1.0], "factor": 0.95},
                   "STRAIN": 0.008}


def use_implicit_series() -> None:
    """Switch the module's constants to the implicit series' (before any run or report)."""
    g = globals()
    g.update({k: (dict(v) if isinstance(v, dict) else v) for k, v in IMPLICIT_SERIES.items()})
    g["H_S"] = -G * S / (3 * G - S)


def config(nx: int, reg: bool, r: float = R, d: float = D,
           scheme: str = "implicit", transit: float | None = None) -> FemBiaxialConfig:
    fem = {"tangent": {"method": "perturbation_every_iteration"}, "ED": None, "EF": 1e-6,
           "max_iterations": 30, "initial_step": 4e-4, "min_step": 2e-6, "max_step": 4e-4}
    if scheme == "explicit":
        # both platens move, damping against the platens' affine field: the load enters from
        # both ends, so the band nucleates at the weak spot, not under the moving platen
        # (measured with the second gradient, D = 0.06: with the top platen alone a wedge
        # formed under it on 20 × 40, and a diffuse X on 5 × 10; the one-element weak spot is
        # a small imperfection for a band four elements wide)
        fem = {"scheme": "explicit",
               "explicit": {"transit_strain": transit or TRANSIT, "row_every": 2.5e-4,
                            "platen_motion": "both", "damping_frame": "affine"}}
    if reg:
        fem["regularisation"] = {"kind": "second_gradient", "D": d, "r": r}
    return FemBiaxialConfig.model_validate({
        "name": f"study{nx}", "mesh": {"width": 1.0, "height": 2.0, "nx": nx, "ny": 2 * nx},
        "pattern": {"kind": "homogeneous", "labels": ["soft"]},
        "material": {"kind": "softening_plasticity", "E": E, "nu": NU, "yield_stress": SY,
                     "softening_modulus": S, "residual_yield_stress": SR,
                     "weak": dict(WEAK)},
        "loading": {"confining_pressure": 1.0, "max_axial_strain": STRAIN, "platens": "smooth"},
        "fem": fem, "executor": {"kind": "serial", "workers": 1}})


def run_one(nx: int, reg: bool, out: Path, r: float = R, d: float = D,
            scheme: str = "implicit", transit: float | None = None) -> dict:
    """Run one mesh; save rows (strain, q, ε_d, u, κ) to an npz and return its summary."""
    cfg = config(nx, reg, r, d, scheme, transit)
    sim = build_simulation(cfg)
    rows = [sim.initial_record()]

    def law_state():
        return sim.committed if scheme == "implicit" else sim.state.law_state

    kappa = [np.array(law_state()["kappa"])]

    def on_row(rec):
        rows.append(rec)
        kappa.append(np.array(law_state()["kappa"]))

    t0 = time.perf_counter()
    status, cause = sim.run(STRAIN * sim.mesh.height, on_row)
    wall = time.perf_counter() - t0
    tag = f"{nx}_{'sg' if reg else 'none'}" + (f"_r{r:g}" if reg and r != R else "") \
        + (f"_D{d:g}" if reg and d != D else "")
    np.savez_compressed(out / f"{tag}.npz",
                        ea=[x.scalars["axial_strain"] for x in rows],
                        q=[x.scalars["q_over_p"] for x in rows],
                        dev=np.array([x.gp_dev_strain for x in rows]),
                        u=np.array([x.displacement for x in rows]), kappa=np.array(kappa),
                        factor=np.array(sim.law.yield_factor if sim.law.yield_factor is not None
                                        else np.ones(sim.mesh.n_gauss)),
                        nx=nx, wall=wall, status=status, cause=cause,
                        iterations=sum(x.scalars["iterations"] for x in rows[1:]),
                        dt=getattr(getattr(sim, "state", None), "dt", np.nan))
    return {"tag": tag, "status": status, "cause": cause, "wall": wall, "rows": len(rows)}


def dissipation(kappa: np.ndarray, factor: np.ndarray, dv: np.ndarray, k0: int) -> float:
    """Σ_g ∫ σ_y dκ dV from row k0 to the last (trapezoid in κ between rows)."""
    sy = factor * np.maximum(SY - S * kappa, SR)                         # (k, ng)
    dk = np.diff(kappa[k0:], axis=0)
    return float(np.sum(0.5 * (sy[k0:-1] + sy[k0 + 1:]) * dk * dv))


def profile_fwhm(dist: np.ndarray, excess: np.ndarray, bw: float) -> float:
    """FWHM of the binned profile excess(dist) (bins bw), linearly interpolated at half the
    peak on both flanks."""
    b = np.floor(dist / bw).astype(int)
    b0 = b.min()
    sums = np.bincount(b - b0, weights=excess)
    counts = np.bincount(b - b0)
    keep = counts > 0
    centres = (np.nonzero(keep)[0] + b0 + 0.5) * bw
    prof = sums[keep] / counts[keep]
    return half_max_width(centres, prof)


def analyse(path: Path) -> dict:
    z = np.load(path, allow_pickle=False)
    nx = int(z["nx"])
    cfg = config(nx, False)
    from femdem_cli.fem.mesh import rectangle_mesh
    mesh = rectangle_mesh(1.0, 2.0, nx, 2 * nx)
    h = 1.0 / nx
    ea, q, dev, u = z["ea"], z["q"], z["dev"], z["u"]
    k = len(ea) - 1
    peak = int(np.argmax(q))
    x = gauss_point_coordinates(mesh, mesh.nodes + u[k])
    band = bands.measure(x, dev[k], h)
    out = {"nx": nx, "h": h, "status": str(z["status"]), "end_strain": float(ea[-1]),
           "peak_q": float(q[peak]), "peak_strain": float(ea[peak]), "wall": float(z["wall"]),
           "iterations": int(z["iterations"]), "band_width": band.width * h,
           "inclination": band.inclination, "localised": bool(band.localised)}
    dv = step_geometry(mesh.nodes, mesh.elements).dv_n.reshape(-1)
    out["dissipated"] = dissipation(z["kappa"], z["factor"], dv, peak)
    if band.localised:
        a = math.radians(band.inclination)
        normal = np.array([-math.sin(a), math.cos(a)])
        tangent = np.array([math.cos(a), math.sin(a)])
        dist, along = (x - band.point) @ normal, (x - band.point) @ tangent
        sel = np.abs(along) < 0.35          # the band's middle, away from the sides
        # the profile femdem plot measures: the last row's ε_d excess over its median
        excess = np.clip(dev[k] - np.median(dev[k]), 0.0, None)
        bins = np.floor(dist[sel] / (0.5 * h)).astype(int)
        b0 = bins.min()
        cnt = np.bincount(bins - b0)
        prof = np.bincount(bins - b0, weights=excess[sel]) / np.maximum(cnt, 1)
        out["profile"] = ((np.arange(len(prof)) + b0 + 0.5) * 0.5 * h)[cnt > 0].tolist(), \
            prof[cnt > 0].tolist()
        # the closed form's quantity: the rate profile of the softening band, the ε_d increment
        # while the load falls from 10 % to 40 % of its post-peak drop (before the band's
        # centre reaches the residual plateau), about the line fitted at the window's end
        drop = (q[peak] - q[peak:]) / (q[peak] - q[-1])
        k0, k1 = peak + int(np.argmax(drop >= 0.1)), peak + int(np.argmax(drop >= 0.4))
        x1 = gauss_point_coordinates(mesh, mesh.nodes + u[k1])
        b1 = bands.measure(x1, dev[k1], h)
        if b1.localised and k1 > k0:
            a1 = math.radians(b1.inclination)
            d1 = (x1 - b1.point) @ np.array([-math.sin(a1), math.cos(a1)])
            l1 = (x1 - b1.point) @ np.array([math.cos(a1), math.sin(a1)])
            inc = dev[k1] - dev[k0]
            ex1 = np.clip(inc - np.median(inc), 0.0, None)
            keep = np.abs(l1) < 0.35
            out["fwhm_rate"] = profile_fwhm(d1[keep], ex1[keep], 0.25 * h)
            out["kappa_max_window"] = float(z["kappa"][k1].max())
    out["curve"] = (ea.tolist(), q.tolist())
    return out


def curve_gap(a: dict, b: dict) -> float:
    """Largest |q_a − q_b| past the peak over the common strain range, over q_peak."""
    ea, qa = map(np.asarray, a["curve"])
    eb, qb = map(np.asarray, b["curve"])
    lo = max(a["peak_strain"], b["peak_strain"])
    hi = min(ea[-1], eb[-1])
    grid = np.linspace(lo, hi, 200)
    return float(np.max(np.abs(np.interp(grid, ea, qa) - np.interp(grid, eb, qb)))
                 / max(a["peak_q"], b["peak_q"]))


def report(out: Path) -> None:
    res = {p.stem: analyse(p) for p in sorted(out.glob("*.npz"))}
    w_cf, fwhm_cf = closed_form(D, H_S, G)
    print(f"closed form: H_s = {H_S:.4g}, FWHM of the rate profile {fwhm_cf:.4f} "
          f"(pi sqrt(D/|H_s|) = {math.pi * math.sqrt(D / abs(H_S)):.4f})")
    print("| mesh | reg | status | end strain | peak q/σ0 | width (bands) | rate FWHM "
          "| incl. ° | dissipated after peak | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for tag, r in sorted(res.items(), key=lambda kv: (kv[0].split("_")[1:], kv[1]["nx"])):
        print(f"| {r['nx']}×{2 * r['nx']} | {tag.split('_', 1)[1]} | {r['status']} | "
              f"{r['end_strain']:.4g} | {r['peak_q']:.4f} | {r['band_width']:.3f} | "
              f"{r.get('fwhm_rate', float('nan')):.3f} | {r['inclination']:.1f} | "
              f"{r['dissipated']:.4g} | {r['wall']:.0f} |")
    for reg in ("sg", "none"):
        if f"20_{reg}" in res and f"40_{reg}" in res:
            print(f"{reg}: post-peak curves 20×40 vs 40×80 differ by "
                  f"{100 * curve_gap(res[f'20_{reg}'], res[f'40_{reg}']):.2f} % of the peak")
    (out / "summary.json").write_text(json.dumps(res, indent=1))
    figure(res, out / "mesh_study.png", fwhm_cf)


def figure(res: dict, path: Path, fwhm_cf: float) -> None:
    """Profiles without and with the regularisation, width against h, load curves."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(19, 4.6))
    colours = {5: "C0", 10: "C1", 20: "C2", 40: "C3"}
    for tag, r in sorted(res.items(), key=lambda kv: kv[1]["nx"]):
        parts = tag.split("_")
        if len(parts) != 2:
            continue
        reg = parts[1] == "sg"
        c, ls = colours.get(r["nx"], "k"), "-" if reg else ":"
        lab = f"{r['nx']}×{2 * r['nx']} {'second gradient' if reg else 'none'}"
        if "profile" in r:
            d, p = map(np.asarray, r["profile"])
            ax[1 if reg else 0].plot(d, p / p.max(), ls, marker=".", ms=3, color=c, label=lab)
        ea, q = r["curve"]
        ax[3].plot(100 * np.asarray(ea), q, ls, color=c, label=lab)
    for a, t in ((ax[0], "without regularisation"),
                 (ax[1], f"second gradient, D = {D:g}, r = {R:g}")):
        a.set(xlabel="distance from the band's line (specimen units)",
              ylabel="ε_d excess / its maximum (last row)", xlim=(-0.5, 0.5),
              title=f"profile across the band: {t}")
        a.axhline(0.5, color="0.6", lw=0.8, ls=":")
    for reg, mk, name in (("sg", "o-", "second gradient"), ("none", "s:", "none")):
        pts = sorted((r["h"], r["band_width"], r.get("fwhm_rate", np.nan))
                     for t, r in res.items() if t.split("_")[1:] == [reg])
        if pts:
            h, w, wr = map(np.array, zip(*pts))
            ax[2].plot(h, w, mk, label=f"{name}: band width (bands.measure, last row)")
            if reg == "sg":
                ax[2].plot(h, wr, "^--", alpha=0.7, label=f"{name}: rate FWHM (softening)")
    hh = np.array([0.02, 0.25])
    ax[2].plot(hh, hh, "k--", lw=0.8, label="one element")
    ax[2].axhline(fwhm_cf, color="grey", lw=0.8, label="closed form (rate FWHM)")
    ax[2].set(xlabel="element size h", ylabel="band width (specimen units)",
              title="width against the element size", xscale="log", yscale="log")
    ax[3].set(xlabel="axial strain (%)", ylabel="q / σ0", title="load curves")
    for a in ax:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("what", choices=("run", "report"))
    ap.add_argument("--meshes", type=int, nargs="+", default=[5, 10, 20, 40])
    ap.add_argument("--reg", choices=("both", "sg", "none"), default="both")
    ap.add_argument("--r", type=float, default=R)
    ap.add_argument("--D", type=float, default=None, help=f"default {D:g}")
    ap.add_argument("--scheme", choices=("implicit", "explicit"), default="implicit")
    ap.add_argument("--transit", type=float, default=None,
                    help=f"explicit transit strain (default {TRANSIT:g})")
    ap.add_argument("--implicit-series", action="store_true",
                    help="the implicit series' law, D, weak spot and strain (S = 20, D = 0.04, "
                         "0.95 at (0.5, 1.0), to 0.8 %%); give it to report too")
    ap.add_argument("--weak-size", type=float, nargs=2, default=None, metavar=("W", "H"),
                    help="weaken a region of this size about the weak spot (material.weak.size) "
                         "instead of the one element holding it; give it to report too")
    a = ap.parse_args(argv)
    if a.implicit_series:
        use_implicit_series()
    if a.weak_size:
        WEAK["size"] = list(a.weak_size)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.what == "report":
        report(a.out)
        return
    for nx in a.meshes:
        for reg in ((True, False) if a.reg == "both" else (a.reg == "sg",)):
            print(run_one(nx, reg, a.out, a.r, D if a.D is None else a.D, a.scheme, a.transit),
                  flush=True)


if __name__ == "__main__":
    main()
