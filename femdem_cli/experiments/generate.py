"""Runner of ``generate-revs``: the paper's REV population (section 3.2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femdem_cli import interrupts
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.dem.prepare import Preparation, measures, prepare
from femdem_cli.dem.state import DemParams
from femdem_cli.dem.warmup import warm_up
from femdem_cli.experiments.runner import BatchRun, run_batch
from femdem_cli.io.schema import TMP
from femdem_cli.io.revs_file import write_rev, write_summary
from femdem_cli.progress import SILENT, Reporter
from femdem_cli.status import Status, write as write_status


def material(cfg: GenerateConfig) -> DemParams:
    d = cfg.dem
    return DemParams.from_material(d.kappa, d.kt_over_kn, d.friction, d.damping, d.density,
                                   cfg.pressure, d.f_dt, d.integrator)


def preparation(cfg: GenerateConfig) -> Preparation:
    p = cfg.preparation
    return Preparation(n_particles=cfg.n_particles, radius_ratio=cfg.radius_ratio,
                       distribution=cfg.distribution, shake_diameters=p.shake_diameters,
                       IN=p.IN, LE=p.LE, min_iterations=p.min_iterations,
                       max_iterations=p.max_iterations, check_every=p.check_every,
                       stress_tolerance=p.stress_tolerance, servo_gain=p.servo_gain,
                       friction=p.friction)


def generate_one(task: tuple[int, int, int, dict]) -> dict:
    """Prepare assembly k of ``count`` from ``seed``: a pure function of its arguments."""
    k, seed, count, cfg_dict = task
    cfg = GenerateConfig.model_validate(cfg_dict)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(count)[k])
    mat = material(cfg)
    with interrupts.deferred():  # a Ctrl-C inside numba's compiler can crash the process
        warm_up(mat.integrator)
    try:
        state, info, stages = prepare(rng, preparation(cfg), mat)
        # measured with the friction the REV was prepared under (its tangential forces count)
        meas = measures(state, mat.with_(friction=cfg.preparation.friction or 0.0))
    except RuntimeError as exc:
        return {"k": k, "error": str(exc)}
    return {"k": k, "state": state, "info": info, "stages": stages, "measures": meas}


def _rev_attrs(r: dict, mat: DemParams) -> dict:
    m, info = r["measures"], r["info"]
    attrs = {"pf": m["pf"], "cn": m["cn"], "rs": m["rs"], "rattlers": m["rattlers"],
             "stress": m["stress"], "friction": mat.friction, "kn": mat.kn, "kt": mat.kt,
             "damping": mat.damping, "density": mat.density, "pressure": mat.pressure,
             "seed_index": r["k"], "equilibrium_reached": info["equilibrium_reached"],
             "steps_shake": info["steps_shake"], "steps_compaction": info["steps_compaction"],
             "steps_hold": info["steps_hold"], "wall_time": info["wall_time"], "dt": info["dt"]}
    for ck, cv in info["criteria"].items():
        attrs[f"criteria_{ck}"] = cv
    return attrs


def _write_item(f, name: str, r: dict, mat: DemParams) -> None:
    if "error" in r:
        g = f["failures"].require_group(name)
        g.attrs["error"] = r["error"]
        return
    write_rev(f["revs"], name, r["state"], _rev_attrs(r, mat), r["stages"])


def _finish(f) -> dict:
    """Summary, statistics and status from what the file holds, REVs in name order (so a
    resumed file is the same as an uninterrupted one)."""
    names = sorted(n for n in f["revs"] if not n.startswith(TMP))
    rows = [(n.encode(), f["revs"][n].attrs["pf"], f["revs"][n].attrs["cn"],
             f["revs"][n].attrs["rs"], bool(f["revs"][n].attrs["equilibrium_reached"]))
            for n in names]
    failed = sorted(f["failures"])
    if "summary" in f:
        del f["summary"]
    write_summary(f, rows)
    f.attrs["failures"] = "; ".join(f"rev {int(n)}: {f['failures'][n].attrs['error']}" for n in failed)
    stats = summary_stats(rows)
    stats["not_in_equilibrium"] = sum(1 for r in rows if not r[4])
    stats["failed"] = len(failed)
    stats["wall_time"] = float(sum(f["revs"][n].attrs["wall_time"] for n in names))
    for k, v in stats.items():
        f.attrs[f"stat_{k}"] = v
    write_status(f.attrs, Status.PARTIAL if failed else Status.COMPLETED, "")
    return stats


def run_generate(cfg: GenerateConfig, out: Path, *, overwrite: bool = False,
                 resume: bool = False, reporter: Reporter = SILENT) -> dict:
    """Generate ``cfg.count`` REVs into ``out``, each written as it finishes; returns the
    summary statistics. ``resume`` continues an interrupted file, skipping finished REVs."""
    out = Path(out)
    cfg_dict = cfg.model_dump(mode="json")
    mat = material(cfg)

    def recall(f) -> dict:
        reporter.log(f"{out}: already complete")
        return {k[5:]: v for k, v in f.attrs.items() if k.startswith("stat_")}

    def failure(f, stats: dict) -> str | None:
        if not stats.get("failed", 0):
            return None
        failures = str(f.attrs.get("failures", ""))
        return (f"{out}: {stats['failed']} of {cfg.count} REVs failed (the file holds the "
                f"others): " + "; ".join(failures.split("; ")[:3]))

    spec = BatchRun(
        kind="revs", cfg=cfg, seed=cfg.seed, groups=("revs", "failures"),
        items={f"{k:03d}": (k, cfg.seed, cfg.count, cfg_dict) for k in range(cfg.count)},
        work=generate_one, write=lambda f, name, r: _write_item(f, name, r, mat),
        summarise=_finish, recall=recall, failure=failure, executor=cfg.executor,
        title="generate-revs", noun="REVs done",
        info=lambda r: (f"rev {r['k']}: PF {r['measures']['pf']:.4f} CN {r['measures']['cn']:.3f}"
                        if "error" not in r else f"rev {r['k']}: {r['error']}"))
    return run_batch(spec, out, overwrite=overwrite, resume=resume, reporter=reporter)


def summary_stats(rows: list[tuple]) -> dict:
    """Mean, sample std and range over the REVs in equilibrium (the ones select may choose)."""
    rows = [r for r in rows if r[4]]
    pf = np.array([r[1] for r in rows])
    cn = np.array([r[2] for r in rows])
    rs = np.array([r[3] for r in rows])
    if len(rows) == 0:
        return {"count": 0}
    return {"count": len(rows), "pf_mean": float(pf.mean()), "pf_std": float(pf.std(ddof=1)) if len(pf) > 1 else 0.0,
            "cn_mean": float(cn.mean()), "cn_std": float(cn.std(ddof=1)) if len(cn) > 1 else 0.0,
            "rs_min": float(rs.min()), "rs_max": float(rs.max())}


def summary_line(out: Path, stats: dict) -> str:
    """The one-line report of a population, beside the paper's values."""
    if stats.get("count", 0) == 0:
        return f"{out}: no REV in equilibrium (failed: {stats.get('failed', 0)})"
    return (f"{out}: {stats['count']} REVs"
            f" | PF {stats['pf_mean']:.4f} ± {stats['pf_std']:.4f} (paper 0.8157 ± 0.004)"
            f" | CN {stats['cn_mean']:.3f} ± {stats['cn_std']:.3f} (paper 4.153 ± 0.015)"
            f" | RS in [{stats['rs_min']:.4f}, {stats['rs_max']:.4f}]"
            f" | not in equilibrium: {stats['not_in_equilibrium']}, failed: {stats['failed']}")
