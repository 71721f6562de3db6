"""Which config model a YAML file is for (show-config, sweep), guessed from its keys."""

from __future__ import annotations

from femdem_cli.errors import InputError


def model_for(kind: str | None, data: dict):
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.config.demo import DemoConfig
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.config.revs import GenerateConfig
    from femdem_cli.config.sweep import SweepConfig

    models = {"generate-revs": GenerateConfig, "dem-biaxial": DemBiaxialConfig,
              "fem-biaxial": FemBiaxialConfig, "demo": DemoConfig,
              "sweep": SweepConfig}
    if kind is not None:
        if kind not in models:
            raise InputError(f"--kind {kind}: expected one of {', '.join(models)}")
        return models[kind]
    if "experiment" in data and "base" in data:
        return models["sweep"]
    if "generate" in data:
        return models["demo"]
    if "count" in data or "n_particles" in data:
        return models["generate-revs"]
    if "mesh" in data or "pattern" in data:
        return models["fem-biaxial"]
    if "labels" in data or "max_axial_strain" in data or "lateral" in data:
        return models["dem-biaxial"]
    return None
