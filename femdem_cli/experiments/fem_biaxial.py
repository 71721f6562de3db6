"""Runner of ``femdem fem-biaxial``: config -> a scheme -> fem_<name>.h5.

Both schemes are a ``fem/record.Scheme`` (``fem/biaxial.py``, the implicit Newton loop; with
``fem.scheme: explicit``, ``fem/explicit.py``) driven by one loop (:func:`_run`): start or
resume, a row at a time, checkpoint, finish. What differs lies in :class:`_SchemeRun` (the
row's warning, its progress line, the file's final attributes). Tangent methods:
``fem/tangent_methods.py`` (one table: the Newton policy and the DEM "how" of each).

Files: a run writes its result whole at most every ``fem.checkpoint_every`` seconds and at the
end, both schemes (``io/fem_file.py`` gives the reasons). A new
result is written in place; one that replaces an existing result (``--overwrite``) is written
beside it as ``<out>.part`` and renamed over it only once finished (completed or stopped with a
recorded status), so an interrupted overwrite loses nothing. ``--resume`` continues the
``.part`` file if there is one, else the result itself. The writer lock (``io/locks.py``,
through ``io/outputs.Destination``) refuses a second run on the same result, ``--overwrite``
or not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femdem_cli.config.base import dump_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.resume import refusal
from femdem_cli.errors import InputError, RunFailed
from femdem_cli.experiments.advice import (fem_config_warnings, min_iterations_warning,
                                          band_width_warning, penalty_warning)
from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.explicit import ExplicitOptions, ExplicitSimulation
from femdem_cli.fem.record import RowRecord, Scheme
from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.materials_elastic import LinearElastic, lame
from femdem_cli.fem.mesh import (element_at, element_of_gauss_point, gauss_point_coordinates,
                                 rectangle_mesh)
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.second_gradient import SecondGradient
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.fem.tangent_methods import policy_of
from femdem_cli.fem.softening import SofteningPlasticity
from femdem_cli.fem.patterns import build_pattern, needs_resolution, resolve_labels
from femdem_cli.io import inputs as input_files
from femdem_cli.io.fem_file import FemWriter, read_fem
from femdem_cli.io.outputs import Destination
from femdem_cli.io.xdmf import sidecar_failed, write_xdmf, xdmf_paths
from femdem_cli.progress import SILENT, Reporter
from femdem_cli.status import Status



def default_out(cfg: FemBiaxialConfig) -> Path:
    return Path("results") / f"fem_{cfg.name}.h5"


def make_law(cfg: FemBiaxialConfig, labels: np.ndarray) -> GaussPointLaw:
    m = cfg.material
    if m.kind == "dem":
        from femdem_cli.experiments.fem_dem import make_dem_law

        return make_dem_law(cfg, labels)
    if m.kind == "linear_elastic":
        return LinearElastic(m.E, m.nu)
    if m.kind == "softening_plasticity":
        return SofteningPlasticity(m.E, m.nu, m.yield_stress, m.softening_modulus,
                                   m.residual_yield_stress, yield_factors(cfg))
    _, mu = lame(m.E, m.nu)
    if mu <= cfg.loading.confining_pressure:
        raise InputError(f"material.E: neo_hookean needs shear modulus E/2(1+nu) = {mu:.4g} > "
                         f"loading.confining_pressure = {cfg.loading.confining_pressure}")
    return NeoHookean(m.E, m.nu)


def yield_factors(cfg: FemBiaxialConfig) -> np.ndarray:
    """(ng,) the yield factor of each Gauss point: ``material.weak.factor`` in the element
    containing ``material.weak.at`` (and, given ``size``, in every element whose centre lies
    strictly inside the region of that size about it), 1 elsewhere."""
    mc, weak = cfg.mesh, cfg.material.weak
    mesh = rectangle_mesh(mc.width, mc.height, mc.nx, mc.ny)
    factor = np.ones(mesh.n_elements)
    if weak is not None:
        factor[element_at(mesh, *weak.at)] = weak.factor
        if weak.size is not None:
            centre = mesh.nodes[mesh.elements[:, :4]].mean(axis=1)            # (ne, 2)
            # strictly inside (1e-9 of the specimen absorbs roundoff): a region one element
            # of a coarse mesh across, about that element's edge, is the element holding `at`
            tol = 1e-9 * max(mc.width, mc.height)
            inside = np.all(np.abs(centre - np.asarray(weak.at)) < 0.5 * np.asarray(weak.size)
                            - tol, axis=1)
            factor[inside] = weak.factor
    return factor[element_of_gauss_point(mesh)]


def element_labels(cfg: FemBiaxialConfig) -> np.ndarray:
    """The pattern's REV label per element, strong/weak resolved from ``ranking``."""
    mc, p = cfg.mesh, cfg.pattern
    try:
        labels = build_pattern(p.kind, mc.nx, mc.ny, p.labels, p.weak_fraction, p.seed, p.element, p.rows)
    except ValueError as exc:
        raise InputError(f"pattern: {exc}")
    if needs_resolution(labels) and cfg.material.kind == "dem":
        if cfg.ranking is None:
            raise InputError("pattern: labels strong/weak need `ranking` (a dem_biaxial.h5)")
        from femdem_cli.io.dem_biaxial_file import read_ranking

        labels = resolve_labels(labels, read_ranking(cfg.ranking))
    return labels


def explicit_options(cfg: FemBiaxialConfig) -> ExplicitOptions:
    # the REV call's business (experiments/fem_dem.point_params), not the FE's
    return ExplicitOptions(**cfg.fem.explicit.model_dump(
        exclude={"stress_window", "rev_stress", "lazy"}))


def regularisation(cfg: FemBiaxialConfig, mesh) -> SecondGradient | None:
    """The second-gradient terms of ``fem.regularisation`` (None for kind none)."""
    reg = cfg.fem.regularisation
    return None if reg.kind == "none" else SecondGradient(mesh, reg.D, reg.r)


def build_simulation(cfg: FemBiaxialConfig, law: GaussPointLaw | None = None) -> Scheme:
    """The simulation of a config; its law holds workers until ``sim.law.close()``."""
    mc, f = cfg.mesh, cfg.fem
    mesh = rectangle_mesh(mc.width, mc.height, mc.nx, mc.ny)
    labels = element_labels(cfg)
    sg = regularisation(cfg, mesh)
    if f.scheme == "explicit":
        law = make_law(cfg, labels) if law is None else law
        try:
            return ExplicitSimulation(mesh, labels, law, cfg.loading.confining_pressure,
                                      cfg.loading.platens, explicit_options(cfg), sg)
        except BaseException:
            law.close()
            raise
    policy = TangentPolicy(policy_of(f.tangent.method), f.tangent.n_steps)
    newton = NewtonOptions(ED=f.ED, EF=f.EF, max_iterations=f.max_iterations,
                           acceleration=f.acceleration)
    ctrl = StepController(f.initial_step, f.min_step, f.max_step,
                          easy_iterations=max(3, f.max_iterations // 4))
    law = make_law(cfg, labels) if law is None else law
    try:
        return BiaxialSimulation(mesh, labels, law, cfg.loading.confining_pressure,
                                 cfg.loading.platens, policy, newton, ctrl, sg)
    except BaseException:
        law.close()
        raise


def run_fem_biaxial(cfg: FemBiaxialConfig, out: Path, *, overwrite: bool = False,
                    resume: bool = False, reporter: Reporter = SILENT,
                    law: GaussPointLaw | None = None) -> str:
    """Run the biaxial test; return the final status. Raises RunFailed (file written and
    valid) when the run stopped early. ``law`` replaces the configured material (tests)."""
    out = Path(out)
    config_text = dump_config(cfg)
    dest = Destination.open(out, inputs=[cfg.revs, cfg.ranking], overwrite=overwrite,
                            resume=resume, kind="fem_biaxial")
    try:
        found = input_files.digests({"revs": cfg.revs, "ranking": cfg.ranking})
        if dest.resuming:
            old = read_fem(dest.work)   # whole: a damaged file is refused, not continued
            why = refusal(str(old.attrs.get("config", "")), cfg, dest.work,
                          inputs_by_content=input_files.stored(old.attrs) is not None)
            if why is not None:
                raise InputError(why)
            input_files.check(old.attrs, found, dest.work)
            if old.status == Status.UNSTABLE:
                raise InputError(f"{dest.work}: the run ended unstable ({old.cause}); "
                                 "--resume would meet the same instability: change the "
                                 "numerics and rerun with --overwrite")
            if old.status == Status.COMPLETED:
                dest.commit()
                reporter.summary(f"{cfg.name}: already completed ({old.n_steps - 1} steps) -> {out}")
                return Status.COMPLETED.value
        sim = build_simulation(cfg, law)
        try:
            status, cause, writer = _run(cfg, sim, dest.work, config_text, dest.resuming,
                                         reporter, _config_warnings(cfg, sim.law, reporter),
                                         found)
        finally:
            sim.law.close()
        # the ParaView sidecar is part of the result: a replacement takes the old one's place
        # only with it (a failure removes the replacement: Destination.release); a fresh
        # result is complete without it and says how to write it later
        xml, data = xdmf_paths(out)
        try:
            data_tmp = dest.side(data)           # renamed before the XML that reads it
            write_xdmf(dest.side(xml), data_tmp, writer.mesh, writer.rows, data.name)
        except OSError as exc:
            if dest.work != out:
                dest.discard()
            raise sidecar_failed(exc, xml, out, replaced=dest.work != out) from None
        dest.commit()        # finished (completed or stopped with its cause): it replaces
    finally:
        dest.release()
    ea = sim.top_displacement / sim.mesh.height
    steps = writer.rows
    peak = max(steps["q_over_p"]) if steps["q_over_p"] else np.nan
    if cfg.fem.scheme == "explicit":
        work = (f"{int(np.sum(steps['macro_steps']))} macro steps, "
                f"{np.sum(steps['dem_steps']):.3g} particle-steps")
    else:
        work = (f"{int(np.sum(steps['iterations']))} Newton iterations, "
                f"{int(np.sum(steps['step_cuts']))} cuts")
    reporter.summary(f"{cfg.name}: {status} after {sim.row} steps at axial strain {ea:.4g}, "
                     f"peak q/sigma0 {peak:.4g}, {work}, "
                     f"{np.sum(steps['wall_time']):.2f} s -> {out}")
    if status != Status.COMPLETED:
        raise RunFailed(f"{cfg.name}: {status}: {cause} (results up to axial strain {ea:.4g} in {out})")
    return status


def _config_warnings(cfg: FemBiaxialConfig, law: GaussPointLaw, reporter: Reporter) -> list[str]:
    """advice.py's warnings for this config and its REVs, shown as they are found."""
    found = fem_config_warnings(cfg, law.grains)
    for check in (penalty_warning, band_width_warning):
        if (w := check(cfg)) is not None:
            found.append(w)
    for w in found:
        reporter.warn(w)
    return found


def _totals(steps: dict) -> dict:
    """The root ``*_total`` attributes both schemes write: time split and DEM work."""
    return {"wall_time_total": float(np.sum(steps["wall_time"])),
            "dem_time_total": float(np.sum(steps["material_time"])),
            "fe_time_total": float(np.sum(steps["fe_time"])),
            "io_time_total": float(np.sum(steps["io_time"])),
            "dem_steps_total": float(np.sum(steps["dem_steps"])),
            "dem_not_equilibrium_total": int(np.sum(steps["dem_not_equilibrium"]))}


def _open_writer(cfg: FemBiaxialConfig, sim: Scheme, work: Path, config_text: str,
                 continuing: bool, reporter: Reporter, inputs: dict) -> FemWriter:
    """The run's writer: the file continued from its checkpoint (the simulation restored), or
    a new one holding row 0 (the initial state) and its checkpoint, and the hashes of the
    ``inputs`` a resume must find unchanged (``io/inputs.py``)."""
    mesh = sim.mesh
    if continuing:
        writer, ck = FemWriter.resume(work)
        sim.restore(ck)
        reporter.log(f"resuming {cfg.name} at row {sim.row} (axial strain "
                     f"{sim.top_displacement / mesh.height:.4g})")
        return writer
    seed = cfg.pattern.seed if cfg.pattern.kind in ("random", "draw") else None
    writer = FemWriter(work, config_text, nodes=mesh.nodes, elements=mesh.elements,
                       gauss_points=gauss_point_coordinates(mesh),
                       element_rev=sim.gp_labels[::4], seed=seed)
    input_files.record(writer.attrs, inputs)
    rec0 = sim.initial_record()
    writer.append(rec0.scalars, rec0.fields(), sim.checkpoint())
    return writer


def _run(cfg: FemBiaxialConfig, sim: Scheme, work: Path, config_text: str, continuing: bool,
         reporter: Reporter, warnings: list[str], inputs: dict) -> tuple[str, str, FemWriter]:
    """Either scheme's run: a row at a time, the file written at most every
    ``fem.checkpoint_every`` seconds and at the end (``io/fem_file.py``); the checkpoint of
    every row kept in memory when the scheme asks (``Scheme.checkpoint_each_row``), so that a
    stop keeps every row, else taken only when written."""
    import time

    how = _SchemeRun.of(cfg, sim)
    target = cfg.loading.max_axial_strain * sim.mesh.height
    every = cfg.fem.checkpoint_every
    writer = _open_writer(cfg, sim, work, config_text, continuing, reporter, inputs)
    warnings.extend(how.found(writer.rows, warnings))    # what the rows resumed from said
    last_write = [time.monotonic()]
    try:
        with reporter.task(f"fem-biaxial {cfg.name}", total=1000) as advance:
            done = [int(1000 * sim.top_displacement / target)]

            def on_row(rec: RowRecord) -> None:
                w = how.warning(rec, warnings)
                if w is not None:
                    reporter.warn(w)
                    warnings.append(w)
                # the last row's checkpoint is kept for finish, which writes the file
                final = sim.top_displacement >= target * (1 - 1e-12)
                write = time.monotonic() - last_write[0] >= every
                ck = sim.checkpoint() if write or final or sim.checkpoint_each_row else None
                writer.append(rec.scalars, rec.fields(), ck, write=write)
                if write:
                    last_write[0] = time.monotonic()
                now = int(1000 * sim.top_displacement / target + 1e-9)
                advance(now - done[0], how.progress(rec))
                done[0] = now

            status, cause = sim.run(target, on_row, reporter.debug)
    except KeyboardInterrupt:  # rows of the last checkpoint: a stop inside on_row cannot split
        writer.finish(Status.INTERRUPTED.value, "interrupted by the user", to_checkpoint=True)
        raise
    except Exception as exc:
        writer.finish(Status.ERROR.value, f"{type(exc).__name__}: {exc}", to_checkpoint=True)
        raise
    # a budget stop keeps the rows of its last checkpoint, as an interrupt does: --resume
    # continues from there, and the rows of the resumed file are the uninterrupted run's
    kept = writer.ck_rows if status == Status.BUDGET_REACHED else None
    steps = {k: v[:kept] for k, v in writer.rows.items()}
    writer.finish(status, cause, to_checkpoint=kept is not None, **_totals(steps),
                  **how.final_attrs(steps, warnings), warnings="\n".join(warnings))
    return status, cause, writer


# Out-of-balance ratio and kinetic to platen-work ratio above which a row was not quasi-static
# (warned once, and recorded): the implicit scheme converges to E_F <= 0.005 in the shipped
# configs; a kinetic energy of 1 % of the work means the inertia carries a measurable share.
QUASI_STATIC_EF = 0.05
QUASI_STATIC_KINETIC = 0.01
_NOT_QUASI_STATIC = "explicit run not quasi-static"


def _quasi_static_warning(s: dict, start: float, ramp_strain: float, last: bool) -> str | None:
    """The warning for a row of scalars ``s`` that began at axial strain ``start``, if it
    breaks a threshold. Judged are the rows that begin once the platen's ramp is over (during
    it the REVs' initial stresses, not in equilibrium with σ0 to the last digit, are still
    settling, as in the implicit scheme's first Newton step; a row's E_F averages over it),
    and a run's ``last`` row when it ends past the ramp, so that no output spacing leaves a
    run unjudged."""
    judged = start >= ramp_strain * (1 - 1e-9) or (last and s["axial_strain"] > ramp_strain)
    if not judged:
        return None
    if s["EF"] > QUASI_STATIC_EF or s["kinetic_ratio"] > QUASI_STATIC_KINETIC:
        return (f"{_NOT_QUASI_STATIC} at axial strain {s['axial_strain']:.4g}: "
                f"out-of-balance ratio {s['EF']:.3g} (threshold {QUASI_STATIC_EF}), kinetic "
                f"energy / platen work {s['kinetic_ratio']:.3g} (threshold "
                f"{QUASI_STATIC_KINETIC}); lower fem.explicit.transit_strain")
    return None


class _SchemeRun:
    """What the one run loop does differently per scheme: the row's warning (given once), its
    progress line, the final attributes. The implicit scheme's."""

    def __init__(self, cfg: FemBiaxialConfig, sim: Scheme):
        self.cfg, self.sim = cfg, sim

    @staticmethod
    def of(cfg: FemBiaxialConfig, sim: Scheme) -> "_SchemeRun":
        return (_ExplicitRun if cfg.fem.scheme == "explicit" else _SchemeRun)(cfg, sim)

    def found(self, rows: dict, given: list[str]) -> list[str]:
        """The row warnings that rows already written say (a resumed run keeps its own)."""
        return []

    def warning(self, rec: RowRecord, given: list[str]) -> str | None:
        if any(w.startswith("dem.min_iterations") for w in given):
            return None
        return min_iterations_warning(self.cfg, self.sim.law)

    def progress(self, rec: RowRecord) -> str:
        s = rec.scalars
        return (f"step {rec.row} ea={s['axial_strain']:.4g} q/p={s['q_over_p']:.4g} "
                f"it={s['iterations']}")

    def final_attrs(self, steps: dict, warnings: list[str]) -> dict:
        law, policy = self.sim.law, self.sim.policy
        return {"newton_iterations_total": int(np.sum(steps["iterations"])),
                "step_cuts_total": int(np.sum(steps["step_cuts"])),
                "operator_policy": policy.kind,
                "tangent_calls_this_invocation": policy.tangent_calls,
                "tangent_fallbacks_this_invocation": law.cost().tangent_fallbacks,
                "forced_dem_steps_this_invocation": law.cost().forced_particle_steps}


class _ExplicitRun(_SchemeRun):
    def __init__(self, cfg: FemBiaxialConfig, sim: Scheme):
        super().__init__(cfg, sim)
        self.last_strain = 0.0      # where the next row begins

    def _first(self, rows: dict) -> str | None:
        """The first quasi-static warning the rows (from row 1) say, judged whole."""
        ea = rows["axial_strain"]
        for i in range(1, len(ea)):
            s = {k: rows[k][i] for k in ("axial_strain", "EF", "kinetic_ratio")}
            w = _quasi_static_warning(s, ea[i - 1], self.sim.ramp_strain, i == len(ea) - 1)
            if w is not None:
                return w
        return None

    def found(self, rows: dict, given: list[str]) -> list[str]:
        self.last_strain = rows["axial_strain"][-1]
        w = self._first(rows) if len(rows["axial_strain"]) > 1 else None
        return [] if w is None or w in given else [w]

    def warning(self, rec: RowRecord, given: list[str]) -> str | None:
        start, self.last_strain = self.last_strain, rec.scalars["axial_strain"]
        if any(w.startswith(_NOT_QUASI_STATIC) for w in given):
            return None
        last = self.sim.top_displacement >= (self.cfg.loading.max_axial_strain
                                             * self.sim.mesh.height * (1 - 1e-12))
        return _quasi_static_warning(rec.scalars, start, self.sim.ramp_strain, last)

    def progress(self, rec: RowRecord) -> str:
        s = rec.scalars
        return (f"row {rec.row} ea={s['axial_strain']:.4g} q/p={s['q_over_p']:.4g} "
                f"EF={s['EF']:.2g} macro={s['macro_steps']}")

    def final_attrs(self, steps: dict, warnings: list[str]) -> dict:
        ef = np.asarray(steps["EF"][1:], dtype=float)
        kr = np.asarray(steps["kinetic_ratio"][1:], dtype=float)
        return {"scheme": "explicit", "macro_steps_total": int(np.sum(steps["macro_steps"])),
                "newton_iterations_total": 0, "step_cuts_total": 0,
                "max_out_of_balance": float(ef.max()) if ef.size else 0.0,
                "max_kinetic_ratio": float(kr.max()) if kr.size else 0.0,
                "quasi_static": self._first(steps) is None}
