"""Config of ``generate-revs`` (paper section 3.2, Table II)."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field

from femdem_cli.config.base import StrictModel
from femdem_cli.config.common import DemMaterial, ExecutorConfig


class PreparationConfig(StrictModel):
    shake_diameters: float = Field(100.0, gt=0, description="distance each grain travels while shaken")
    IN: float = Field(1.0e-3, gt=0, le=1.0, description="inertial number of the compaction")
    LE: int = Field(2, ge=0, le=5, description="equilibrium level of the final hold")
    min_iterations: int = Field(10_000, ge=1)
    max_iterations: int = Field(2_000_000, ge=1)
    check_every: int = Field(100, ge=1)
    stress_tolerance: float = Field(1.0e-3, gt=0, description="|sigma_ii + P| <= this * P")
    servo_gain: float = Field(0.2, gt=0, le=1.0)
    friction: Optional[float] = Field(
        None, ge=0, description="Coulomb coefficient during compaction and hold; None or 0: "
        "frictionless as in the paper (the REV keeps dem.friction as its test friction)")


class GenerateConfig(StrictModel):
    count: int = Field(24, ge=1)
    n_particles: int = Field(400, ge=2)
    seed: int = Field(2016, ge=0)
    radius_ratio: float = Field(2.5, ge=1.0)
    distribution: Literal["uniform", "uniform_area"] = "uniform"
    pressure: float = Field(1.0, gt=0)
    dem: DemMaterial = DemMaterial()
    preparation: PreparationConfig = PreparationConfig()
    executor: ExecutorConfig = ExecutorConfig()
