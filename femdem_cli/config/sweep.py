"""Config of ``femdem sweep`` (SPEC §10): one base experiment run over overrides of dotted keys.

::

    name: tableA1-RS-A
    experiment: fem-biaxial            # or dem-biaxial
    base: ../paper/fem_homogeneous_RS-A.yaml   # path (relative to this file) or the config inline
    set: {loading.max_axial_strain: 0.02}      # applied to every run
    grid: {dem.IN: [1.0e-4, 5.0e-4], dem.LE: [1, 2]}   # every combination ...
    runs:                                      # ... and/or explicit runs
      - {name: coarse, set: {dem.IN: 1.0e-3}}
    reference: {name: reference, set: {dem.IN: 2.0e-5, dem.LE: 3}}   # or the name of a run

Run names: an explicit run's ``name``; a grid point's is ``key=value`` of each swept key (the
key's last dotted part when that is unambiguous) joined by ``,``. A reference given as overrides
that equal a run's is that run (it is not run twice).
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Dict, List, Literal, Optional, Union

from pydantic import AfterValidator, Field, field_validator, model_validator

from femdem_cli.config.base import StrictModel
from femdem_cli.config.keys import DOTTED, DOTTED_LISTS, BadKey, resolve

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=,-]*")


def _name(v: str) -> str:
    if not NAME.fullmatch(v):
        raise ValueError("a name is letters, digits and . _ + = , - (it names a file or group)")
    return v


Name = Annotated[str, AfterValidator(_name)]
Overrides = Annotated[Dict[str, Any], DOTTED]          # dotted keys of the base experiment
Grid = Annotated[Dict[str, List[Any]], DOTTED_LISTS]


def experiment_model(experiment: Any):
    """The config model of a sweep's base experiment (None for one no sweep runs)."""
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    return {"dem-biaxial": DemBiaxialConfig, "fem-biaxial": FemBiaxialConfig}.get(experiment)


def _dotted(keys) -> None:
    for k in keys:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", str(k)):
            raise ValueError(f"{k!r} is not a dotted config key (e.g. dem.IN)")


def _can_exist(experiment: Any, overrides: dict, lists: bool = False) -> None:
    """Every key of ``overrides`` (a sweep's ``set``, a run's, the ``grid``) can exist in the
    experiment's config, and so can the keys of a mapping value (they merge key by key)."""
    model = experiment_model(experiment)
    if model is None:
        return   # the experiment's own check says what is wrong
    for k, v in overrides.items():
        for value in (v if lists and isinstance(v, list) else [v]):
            try:
                resolve(model, str(k), value)
            except BadKey as exc:
                raise ValueError(str(exc)) from None


class RunSpec(StrictModel):
    name: Name
    set: Overrides = {}

    @field_validator("set")
    @classmethod
    def _keys(cls, v: dict) -> dict:
        _dotted(v)
        return v


class SweepConfig(StrictModel):
    name: Name
    experiment: Literal["dem-biaxial", "fem-biaxial"]
    base: Union[str, Dict[str, Any]] = Field(..., description="base config: a path relative to "
                                                              "this file, or the config inline")
    set: Overrides = {}
    grid: Grid = {}
    runs: List[RunSpec] = []
    reference: Union[str, RunSpec]
    label: Optional[str] = Field(None, description="dem-biaxial: the REV whose curve is compared "
                                                   "(default: the base's only label)")
    keep_results: bool = Field(True, description="keep each run's own result file beside "
                                                 "sweep.h5 (in <stem>.runs/)")

    @field_validator("set", "grid")
    @classmethod
    def _keys(cls, v: dict) -> dict:
        _dotted(v)
        return v

    @field_validator("grid")
    @classmethod
    def _values(cls, v: dict) -> dict:
        for k, vals in v.items():
            if not vals:
                raise ValueError(f"grid.{k}: give at least one value")
        return v

    @field_validator("set", "grid", "runs", "reference")
    @classmethod
    def _keys_exist(cls, v, info):
        experiment = info.data.get("experiment")
        if info.field_name in ("set", "grid"):
            _can_exist(experiment, v, lists=info.field_name == "grid")
        else:
            for spec in (v if isinstance(v, list) else [v]):
                if isinstance(spec, RunSpec):
                    try:
                        _can_exist(experiment, spec.set)
                    except ValueError as exc:
                        raise ValueError(f"run {spec.name}: set: {exc}") from None
        return v

    @classmethod
    def dotted_model(cls, data: dict):
        """What the dotted keys of ``set``, ``grid`` and the runs' ``set`` are keys of."""
        return experiment_model(data.get("experiment")) if isinstance(data, dict) else None

    @model_validator(mode="after")
    def _some_runs(self):
        if not self.grid and not self.runs:
            raise ValueError("a sweep needs `grid` or `runs` (or both)")
        return self
