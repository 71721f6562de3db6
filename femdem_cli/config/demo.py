"""Config of ``femdem demo``: the whole pipeline at toy size, in one file."""

from __future__ import annotations

from typing import Optional

from femdem_cli.config.base import StrictModel
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.revs import GenerateConfig


class DemoConfig(StrictModel):
    out: str = "results/demo"
    generate: GenerateConfig
    dem_biaxial: Optional[DemBiaxialConfig] = None
    # the FE half on its own (a verification material) until the FEM x DEM coupling exists
    fem_biaxial: Optional[FemBiaxialConfig] = None
