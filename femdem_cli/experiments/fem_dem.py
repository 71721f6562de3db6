"""The DEM Gauss-point law of a fem-biaxial config: REVs from the ``revs`` file, REV numerics
from ``dem``, the tangent's "how" from ``fem.tangent``, workers from ``executor``."""

from __future__ import annotations

import numpy as np

from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.coupling.executors import make_executor
from femdem_cli.coupling.lazy import LazyLaw, LazyOptions
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.dem.rev import PointParams
from femdem_cli.errors import InputError
from femdem_cli.fem.tangent_methods import how_of
from femdem_cli.io.revs_file import load_revs


def point_params(cfg: FemBiaxialConfig) -> PointParams:
    d = cfg.dem
    explicit = cfg.fem.scheme == "explicit"
    window = cfg.fem.explicit.stress_window if explicit else 0.0
    rate_free = explicit and cfg.fem.explicit.rev_stress == "rate_free"
    return PointParams(IN=d.IN, LE=d.LE, min_iterations=d.min_iterations,
                       max_iterations=d.max_iterations, stress_window=window,
                       rate_free_stress=rate_free)


# Most DEM steps one REV call may take (1e7 steps of a 400-disk REV are about 90 s on one
# core): a signal stops a call within a step (interrupts.STOP), but the call's work is lost, as
# nothing is kept between converged steps.
MAX_STEPS_PER_CALL = 10_000_000


def check_call_length(cfg: FemBiaxialConfig, revs: dict, material) -> None:
    """Refuse (exit 2, naming dem.IN and the work it implies) a config whose REV calls would
    run longer than ``MAX_STEPS_PER_CALL``: the strain of the largest step (implicit:
    ``fem.max_step``) or of the ramp-free macro strain of a row (explicit) at the rate of
    dem.IN, with relaxation bounded by dem.max_iterations."""
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step

    d = cfg.dem
    if cfg.fem.scheme == "explicit":
        strain = cfg.fem.explicit.row_every      # a call is a fraction of a row
        relax = 0
    else:
        strain = cfg.fem.max_step / cfg.mesh.height
        relax = max(d.min_iterations, d.max_iterations)
    for name, st in revs.items():
        rate = inertial_rate(d.IN, st.mean_diameter(), material.density, material.pressure)
        n = strain / (rate * time_step(st.radius, material)) + relax
        if n > MAX_STEPS_PER_CALL:
            raise InputError(f"dem.IN={d.IN:g} asks {n:.2g} DEM steps per REV call ({name}: a "
                             f"strain of {strain:.3g} at that rate, plus up to {relax} of "
                             f"relaxation), beyond the {MAX_STEPS_PER_CALL:.0e} a call may take "
                             "(an interrupted call loses all of it): raise dem.IN or lower the "
                             "step")


# Most DEM steps one REV may be estimated to take over a run. The estimate is a floor: the
# REV strained once to loading.max_axial_strain at the rate of dem.IN (the run's least work),
# and with the explicit scheme at least one step a macro step, with the implicit scheme
# dem.min_iterations of relaxation at each of its fewest load steps. Every shipped config
# asks at most 1.3e6 (the paper's 400-disk REVs to 8 % at IN 1e-4: 5.3e5 measured, and the
# implicit runs' relaxation); 1e8 steps are 15 min of one such REV on one core, days for a
# paper-size mesh (the implicit scheme's iterations cost 10-30 x its floor again).
MAX_STEPS_PER_REV = 100_000_000


def check_run_length(cfg: FemBiaxialConfig, revs: dict, material) -> None:
    """Refuse (exit 2, one line with the estimate) a config whose REVs would each take more
    than ``MAX_STEPS_PER_REV`` DEM steps over the run, by the floor above."""
    from femdem_cli.config import limits
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step

    d, strain = cfg.dem, cfg.loading.max_axial_strain
    if cfg.fem.scheme == "explicit":
        limits.check_macro_steps(cfg)   # (preflight's too) names the key that drives them
    for name, st in revs.items():
        rate = inertial_rate(d.IN, st.mean_diameter(), material.density, material.pressure)
        floor = strain / (rate * time_step(st.radius, material))
        if cfg.fem.scheme == "explicit":
            macro = limits.macro_steps(cfg)[0]
            n, extra = max(floor, macro), f"; at least one a macro step, of about {macro:.2g}"
            key, value = "dem.IN", f"{d.IN:g}"
        else:
            steps = limits.fem_steps(cfg)
            n = floor + steps * d.min_iterations
            extra = (f", plus dem.min_iterations={d.min_iterations} of relaxation at each of "
                     f"at least {steps:.3g} load steps (fem.max_step={cfg.fem.max_step:g})")
            key, value = (("dem.IN", f"{d.IN:g}") if floor >= steps * d.min_iterations
                          else ("dem.min_iterations", str(d.min_iterations)))
        if n > MAX_STEPS_PER_REV:
            raise InputError(f"{key}={value}: each REV would take at least {n:.2g} DEM steps "
                             f"over the run ({name}: {floor:.2g} to strain it to "
                             f"loading.max_axial_strain={strain:g} at dem.IN={d.IN:g}{extra}), "
                             f"beyond the {MAX_STEPS_PER_REV:.0e} a run may take")


def make_dem_law(cfg: FemBiaxialConfig, labels: np.ndarray) -> DemLaw | LazyLaw:
    if cfg.revs is None:
        raise InputError("revs: material.kind dem needs a REV file (revs: selected.h5, or --revs FILE)")
    wanted = sorted({str(l) for l in labels})
    loaded = load_revs(cfg.revs, wanted)
    materials = {name: mat for name, _, mat, _ in loaded}
    base = materials[wanted[0]]
    if any(m != base for m in materials.values()):
        raise InputError(f"{cfg.revs}: REVs {', '.join(wanted)} have different contact laws; "
                         "one FEM×DEM run takes REVs of one material")
    material = base.with_(f_dt=cfg.dem.f_dt, integrator=cfg.dem.integrator)
    revs = {name: st for name, st, _, _ in loaded}
    check_call_length(cfg, revs, material)
    check_run_length(cfg, revs, material)
    stress = {name: np.asarray(a["stress"], dtype=float) for name, _, _, a in loaded}
    cn = {name: float(a.get("cn", np.nan)) for name, _, _, a in loaded}
    ex, point = cfg.executor, point_params(cfg)

    def executor(states):
        return make_executor(ex.kind, states, material, point, ex.workers, ex.address, ex.cluster)

    law = DemLaw(revs, stress, cn, executor, how=how_of(cfg.fem.tangent.method),
                 PM=cfg.fem.tangent.PM)
    lazy = cfg.fem.explicit.lazy
    if lazy is not None and cfg.fem.scheme == "explicit":
        return LazyLaw(law, LazyOptions(**lazy.model_dump()))
    return law
