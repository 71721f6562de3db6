"""The DEM Gauss-point law of a fem-biaxial config: REVs from the ``revs`` file, REV numerics
from ``dem``, the tangent's "how" from ``fem.tangent``, workers from ``executor``."""

from __future__ import annotations

import numpy as np

from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.coupling.executors import make_executor
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.dem.rev import PointParams
from femdem_cli.errors import InputError
from femdem_cli.fem.tangent_methods import how_of
from femdem_cli.io.revs_file import load_revs


def point_params(cfg: FemBiaxialConfig) -> PointParams:
    d = cfg.dem
    return PointParams(IN=d.IN, LE=d.LE, min_iterations=d.min_iterations,
                       max_iterations=d.max_iterations)


def make_dem_law(cfg: FemBiaxialConfig, labels: np.ndarray) -> DemLaw:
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
    stress = {name: np.asarray(a["stress"], dtype=float) for name, _, _, a in loaded}
    cn = {name: float(a.get("cn", np.nan)) for name, _, _, a in loaded}
    ex, point = cfg.executor, point_params(cfg)

    def executor(states):
        return make_executor(ex.kind, states, material, point, ex.workers, ex.address, ex.cluster)

    return DemLaw(revs, stress, cn, executor, how=how_of(cfg.fem.tangent.method),
                  PM=cfg.fem.tangent.PM)
