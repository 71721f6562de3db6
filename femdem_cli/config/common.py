"""Config pieces shared by several experiment kinds: DEM material, numerics and executors."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field

from femdem_cli.config.base import StrictModel


class DemMaterial(StrictModel):
    """Contact law of paper Table II (kappa = K_n / P) and the DEM numerics."""

    kappa: float = Field(1000.0, gt=0, description="K_n / P")
    kt_over_kn: float = Field(1.0, ge=0)
    friction: float = Field(0.5, ge=0, description="Coulomb coefficient of the tested REV")
    damping: float = Field(0.95, ge=0, lt=1.0, description="fraction of critical damping")
    density: float = Field(1.0, gt=0)
    # gear3 with damping 0.95 is at its stability limit at f_dt 0.1: use <= 0.05 with it
    f_dt: float = Field(0.1, gt=0, le=2.0, description="dt = f_dt * min sqrt(m / K_n)")
    integrator: Literal["verlet", "gear3"] = "verlet"


class DemNumerics(StrictModel):
    """Numerics that a test may change on an already generated REV."""

    LE: int = Field(2, ge=0, le=5, description="equilibrium level of Table I")
    f_dt: float = Field(0.1, gt=0, le=2.0)
    integrator: Literal["verlet", "gear3"] = "verlet"


class Executor(StrictModel):
    """Where the work runs: serial, threads (numba prange), process pool, or dask."""

    kind: Literal["serial", "threads", "process", "dask"] = "process"
    workers: int = Field(2, ge=1)
    address: Optional[str] = None
    cluster: Optional[dict] = None
