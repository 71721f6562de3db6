"""Config of ``femdem demo``: the whole pipeline at toy size, in one file.

The FEM×DEM runs and the sweep read the demo's own REVs and ranking (selected.h5 and
dem_biaxial.h5 in ``out``): their ``revs`` and ``ranking`` keys are filled in by the demo.
"""

from __future__ import annotations

from typing import Optional

from femdem_cli.config.base import StrictModel
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.config.sweep import SweepConfig


class DemoConfig(StrictModel):
    out: str = "results/demo"
    generate: GenerateConfig
    dem_biaxial: Optional[DemBiaxialConfig] = None
    fem_homogeneous: Optional[FemBiaxialConfig] = None
    fem_explicit: Optional[FemBiaxialConfig] = None
    fem_imperfection: Optional[FemBiaxialConfig] = None
    sweep: Optional[SweepConfig] = None
