"""Config of ``dem-biaxial`` (paper section 5.1, Fig. 5)."""

from __future__ import annotations

from typing import List, Literal, Optional

from pydantic import Field, model_validator

from femdem_cli.config.base import StrictModel
from femdem_cli.config.common import DemNumerics, ExecutorConfig


class DemBiaxialConfig(StrictModel):
    revs: Optional[str] = Field(None, description="selected.h5 or revs.h5 (--revs overrides)")
    labels: Optional[List[str]] = Field(None, description="REV labels or ids; all when omitted")
    IN: float = Field(1.0e-4, gt=0, le=1.0)
    max_axial_strain: float = Field(0.08, gt=0, lt=0.5)
    sample_every: float = Field(1.0e-4, gt=0)
    lateral: Literal["constant_stress", "constant_volume"] = "constant_stress"
    # "fixed" (the paper's test): the cell never shears, so the REV may carry a shear stress
    # (the paper REVs start at |sigma_xy| up to 0.055 sigma0 and reach 0.05-0.15 before their
    # peaks); "free": sigma_xy is
    # servoed to 0 and the cell shears, the state a homogeneous FE specimen between smooth
    # platens gives its Gauss points (the reference for a FEM x DEM homogeneous run)
    shear: Literal["fixed", "free"] = Field(
        "fixed", description="cell shear: fixed (L_xy = 0) or free (sigma_xy servoed to 0)")
    # the lateral servo predicts the next step's stress (servo.predictive_rate); gain 1 removes
    # the whole predicted error in that step. The cap is a safety net: it must let the servo
    # answer collapse events after the peak
    servo_gain: float = Field(1.0, gt=0, le=1.0,
                              description="fraction of the predicted lateral-stress error removed per step")
    servo_rate_factor: float = Field(100.0, ge=1.0,
                                     description="lateral strain-rate cap / axial strain rate")
    dem: DemNumerics = DemNumerics()
    executor: ExecutorConfig = ExecutorConfig()

    @model_validator(mode="after")
    def _sampling(self):
        if self.sample_every > self.max_axial_strain:
            raise ValueError("sample_every must not exceed max_axial_strain")
        return self
