"""Config of ``femdem demo``: the whole pipeline at toy size, in one file."""

from __future__ import annotations

from typing import Optional

from femdem_cli.config.base import StrictModel
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.config.revs import GenerateConfig


class DemoConfig(StrictModel):
    out: str = "results/demo"
    generate: GenerateConfig
    dem_biaxial: Optional[DemBiaxialConfig] = None
