"""Config pieces shared by several experiment kinds: DEM material, numerics and executors."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, field_validator, model_validator

from femdem_cli.config.base import StrictModel
from femdem_cli.parallel.addresses import address_parts

# f_dt beyond which an integrator is known to misbehave with damping 0.95 (docs/dem.md,
# tests/dem/test_integrator_stability.py): gear3's linear limit is 0.0995; leapfrog agrees with
# f_dt 0.1 up to 0.3 and saturating instabilities appear from about 0.34.
CLUSTER_KINDS = ("local", "slurm")  # executor.cluster.kind (dask)

STABLE_F_DT = {"verlet": 0.3, "gear3": 0.05}


class _TimeStep(StrictModel):
    f_dt: float = Field(0.1, gt=0, le=2.0, description="dt = f_dt * min sqrt(m / K_n)")
    integrator: Literal["verlet", "gear3"] = "verlet"
    allow_unstable: bool = Field(False, description="run an f_dt beyond the stable limit "
                                                    "(to chart where the method fails)")

    @model_validator(mode="after")
    def _stable(self):
        limit = STABLE_F_DT[self.integrator]
        if self.f_dt > limit and not self.allow_unstable:
            raise ValueError(f"f_dt = {self.f_dt} is beyond the stable limit {limit} of "
                             f"{self.integrator}; set allow_unstable: true to run it anyway")
        return self


class DemMaterial(_TimeStep):
    """Contact law of paper Table II (kappa = K_n / P) and the DEM numerics."""

    kappa: float = Field(1000.0, gt=0, description="K_n / P")
    kt_over_kn: float = Field(1.0, ge=0)
    friction: float = Field(0.5, ge=0, description="Coulomb coefficient of the tested REV")
    damping: float = Field(0.95, ge=0, lt=1.0, description="fraction of critical damping")
    density: float = Field(1.0, gt=0)


class DemNumerics(_TimeStep):
    """Numerics that a test may change on an already generated REV."""

    LE: int = Field(2, ge=0, le=5, description="equilibrium level of Table I")


# schemes of a scheduler another process runs (dask's inproc:// lives inside one process;
# ucx needs ucx-py, checked when the run starts: parallel/dask_client.check_address)
class ExecutorConfig(StrictModel):
    """Where the work runs: serial, threads (a thread pool over GIL-free kernels), a process
    pool, or dask."""

    kind: Literal["serial", "threads", "process", "dask"] = "process"
    workers: int = Field(2, ge=1)
    address: Optional[str] = None
    cluster: Optional[dict] = None

    @field_validator("address")
    @classmethod
    def _address(cls, value: Optional[str]) -> Optional[str]:
        if value is not None:
            address_parts(value)
        return value

    @model_validator(mode="after")
    def _cluster(self):
        # dask's own keywords are checked when the run starts (dask_client.check_executor:
        # dask may not be installed where the config is read); the kind is ours
        if self.cluster is not None:
            kind = self.cluster.get("kind", "local")
            if kind not in CLUSTER_KINDS:
                raise ValueError(f"cluster.kind {kind!r} is not one of {', '.join(CLUSTER_KINDS)}")
            if self.address:
                raise ValueError("give address (a running scheduler) or cluster (one to start), "
                                 "not both")
        return self
