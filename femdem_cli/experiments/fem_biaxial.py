"""Runner of ``femdem fem-biaxial``: config -> BiaxialSimulation -> fem_<name>.h5.

Tangent methods of SPEC §6 on verification (non-DEM) materials map onto the FE operator
policies (``TANGENT_POLICY``): the perturbation family keeps its schedule with the law's exact
tangent standing in for the forward difference (averaged -> ``averaged_first_n`` over
``fem.tangent.n_steps``; every_step -> ``every_step``; every_iteration -> ``exact``);
``contact_stiffness`` and ``condensed`` are free operators recomputed at every iterate, which
for an analytic law is its exact tangent (``exact``); ``elastic`` is the first operator
frozen (``initial``). ``PM`` has no role without an REV.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from femdem_cli.config.base import dump_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import InputError, RunFailed
from femdem_cli.fem.biaxial import BiaxialSimulation, StepRecord
from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.materials_elastic import LinearElastic, lame
from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.fem.patterns import build_pattern
from femdem_cli.io.fem_file import FemWriter, read_checkpoint, read_fem, write_xdmf
from femdem_cli.progress import SILENT, Reporter

TANGENT_POLICY = {
    "perturbation_averaged": "averaged_first_n",
    "perturbation_every_step": "every_step",
    "perturbation_every_iteration": "exact",
    "contact_stiffness": "exact",
    "condensed": "exact",
    "elastic": "initial",
}


def default_out(cfg: FemBiaxialConfig) -> Path:
    return Path("results") / f"fem_{cfg.name}.h5"


def make_law(cfg: FemBiaxialConfig) -> GaussPointLaw:
    m = cfg.material
    if m.kind == "dem":
        raise InputError("material.kind dem: FEM×DEM coupling not built yet")
    if m.kind == "linear_elastic":
        return LinearElastic(m.E, m.nu)
    _, mu = lame(m.E, m.nu)
    if mu <= cfg.loading.confining_pressure:
        raise InputError(f"material.E: neo_hookean needs shear modulus E/2(1+nu) = {mu:.4g} > "
                         f"loading.confining_pressure = {cfg.loading.confining_pressure}")
    return NeoHookean(m.E, m.nu)


def build_simulation(cfg: FemBiaxialConfig, law: GaussPointLaw | None = None) -> BiaxialSimulation:
    mc, p, f = cfg.mesh, cfg.pattern, cfg.fem
    mesh = rectangle_mesh(mc.width, mc.height, mc.nx, mc.ny)
    try:
        labels = build_pattern(p.kind, mc.nx, mc.ny, p.labels, p.weak_fraction, p.seed, p.element, p.rows)
    except ValueError as exc:
        raise InputError(f"pattern: {exc}")
    law = make_law(cfg) if law is None else law
    policy = TangentPolicy(TANGENT_POLICY[f.tangent.method], f.tangent.n_steps)
    newton = NewtonOptions(ED=f.ED, EF=f.EF, max_iterations=f.max_iterations)
    ctrl = StepController(f.initial_step, f.min_step, f.max_step,
                          easy_iterations=max(3, f.max_iterations // 4))
    return BiaxialSimulation(mesh, labels, law, cfg.loading.confining_pressure,
                             cfg.loading.platens, policy, newton, ctrl)


def _fields(rec: StepRecord) -> dict:
    return {"displacement": rec.displacement, "gp_stress": rec.gp_stress,
            "gp_dev_strain": rec.gp_dev_strain, "gp_cn": rec.gp_cn,
            "gp_localisation": rec.gp_localisation}


def run_fem_biaxial(cfg: FemBiaxialConfig, out: Path, *, overwrite: bool = False,
                    resume: bool = False, reporter: Reporter = SILENT,
                    law: GaussPointLaw | None = None) -> str:
    """Run the biaxial test; return the final status. Raises RunFailed (file written and
    valid) when the run stopped early. ``law`` replaces the configured material (tests,
    coupling)."""
    out = Path(out)
    config_text = dump_config(cfg)
    sim = build_simulation(cfg, law)
    mesh = sim.mesh
    target = cfg.loading.max_axial_strain * mesh.height
    seed = cfg.pattern.seed if cfg.pattern.kind == "random" else None

    if resume and out.exists():
        old = read_fem(out, fields=False)
        if old.attrs.get("config") != config_text:
            raise InputError(f"{out}: was written with a different config; cannot --resume")
        if old.status == "completed":
            reporter.summary(f"{cfg.name}: already completed ({old.n_steps - 1} steps) -> {out}")
            return "completed"
        ck = read_checkpoint(out)
        sim.restore(ck)
        writer = FemWriter.reopen(out, sim.step + 1)
        reporter.log(f"resuming {cfg.name} at step {sim.step} (axial strain "
                     f"{sim.top_displacement / mesh.height:.4g})")
    else:
        writer = FemWriter(out, config_text, nodes=mesh.nodes, elements=mesh.elements,
                           gauss_points=gauss_point_coordinates(mesh),
                           element_rev=sim.gp_labels[::4], seed=seed, overwrite=overwrite)
        rec0 = sim.initial_record()
        writer.append(rec0.scalars, _fields(rec0))
        writer.checkpoint(sim.checkpoint())

    t_start = time.perf_counter()
    io_time = [0.0]
    totals = {"iterations": 0, "cuts": 0, "peak": -np.inf}
    try:
        with reporter.task(f"fem-biaxial {cfg.name}", total=1000) as advance:
            done = [int(1000 * sim.top_displacement / target)]

            def on_step(rec: StepRecord) -> None:
                t0 = time.perf_counter()
                writer.append(rec.scalars, _fields(rec))
                writer.checkpoint(sim.checkpoint())
                io_time[0] += time.perf_counter() - t0
                s = rec.scalars
                totals["iterations"] += s["iterations"]
                totals["peak"] = max(totals["peak"], s["q_over_p"])
                now = int(1000 * sim.top_displacement / target + 1e-9)
                advance(now - done[0], f"step {rec.step} ea={s['axial_strain']:.4g} "
                        f"q/p={s['q_over_p']:.4g} it={s['iterations']}")
                done[0] = now

            def on_cut(delta, res) -> None:
                totals["cuts"] += 1
                reporter.debug(f"step {sim.step + 1}: size {delta:.3g} failed: {res.cause}")

            status, cause = sim.run(target, on_step, on_cut)
    except KeyboardInterrupt:
        writer.finish("interrupted", "interrupted by the user")
        writer.close()
        raise
    except Exception as exc:
        writer.finish("error", f"{type(exc).__name__}: {exc}")
        writer.close()
        raise
    wall = time.perf_counter() - t_start
    # run totals from the stored steps, so a resumed run counts what came before it too
    steps = writer.f["steps"]
    writer.finish(status, cause, wall_time_total=float(np.sum(steps["wall_time"][()])),
                  io_time_total=io_time[0],
                  newton_iterations_total=int(np.sum(steps["iterations"][()])),
                  step_cuts_total=int(np.sum(steps["step_cuts"][()])) if "step_cuts" in steps
                  else totals["cuts"],
                  operator_policy=sim.policy.kind,
                  tangent_calls_this_invocation=sim.policy.tangent_calls)
    n_rows = writer.f["steps/axial_strain"].shape[0]
    writer.close()
    try:
        write_xdmf(out, n_rows, mesh.n_nodes, mesh.n_elements)
    except OSError:
        pass
    ea = sim.top_displacement / mesh.height
    peak = totals["peak"]
    reporter.summary(f"{cfg.name}: {status} after {sim.step} steps at axial strain {ea:.4g}"
                     + (f", peak q/sigma0 {peak:.4g}" if np.isfinite(peak) else "")
                     + f", {totals['iterations']} Newton iterations, {totals['cuts']} cuts, "
                       f"{wall:.2f} s -> {out}")
    if status != "completed":
        raise RunFailed(f"{cfg.name}: {status}: {cause} (results up to axial strain {ea:.4g} in {out})")
    return status
