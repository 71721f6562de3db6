"""Config of ``femdem fem-biaxial`` (SPEC §1): one FE biaxial test, DEM or verification material.

Key names are part of the interface. Range checks name the dotted key; the checks that need two
sections (a pattern against the mesh) are reported under ``pattern``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, List, Literal, Optional

from pydantic import Field, ValidationInfo, field_validator, model_serializer, model_validator

from femdem_cli.config.base import StrictModel
from femdem_cli.config.common import DemNumerics, ExecutorConfig
from femdem_cli.fem.tangent_methods import TANGENT_METHODS

PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class MeshConfig(StrictModel):
    width: PosFloat = 1.0
    height: PosFloat = 2.0
    nx: Annotated[int, Field(ge=1, le=1000)] = 5
    ny: Annotated[int, Field(ge=1, le=1000)] = 10


class PatternConfig(StrictModel):
    kind: Literal["homogeneous", "checkerboard", "random", "draw", "imperfection", "map"] = "homogeneous"
    labels: Optional[List[Annotated[str, Field(min_length=1)]]] = None
    weak_fraction: Optional[Annotated[float, Field(ge=0, le=1)]] = None
    seed: Optional[Annotated[int, Field(ge=0)]] = None
    element: Optional[Annotated[List[Annotated[int, Field(ge=0)]], Field(min_length=2, max_length=2)]] = None
    rows: Optional[List[List[Annotated[str, Field(min_length=1)]]]] = None

    @model_validator(mode="after")
    def _per_kind(self):
        need_labels = {"homogeneous": 1, "checkerboard": 2, "random": 2, "imperfection": 2}
        allowed = {"homogeneous": {"labels"}, "checkerboard": {"labels"},
                   "random": {"labels", "weak_fraction", "seed"}, "draw": {"labels", "seed"},
                   "imperfection": {"labels", "element"}, "map": {"rows"}}[self.kind]
        for key in ("labels", "weak_fraction", "seed", "element", "rows"):
            if getattr(self, key) is not None and key not in allowed:
                raise ValueError(f"pattern.{key} does not apply to kind {self.kind}")
        if self.kind in need_labels:
            n = need_labels[self.kind]
            if self.labels is None or len(self.labels) != n:
                what = "[label]" if n == 1 else "[strong, weak]"
                raise ValueError(f"pattern.labels: kind {self.kind} needs {n} label(s) {what}")
        if self.kind == "draw":
            if self.labels is None or len(set(self.labels)) < 2 or self.seed is None:
                raise ValueError("pattern: kind draw needs labels (two or more distinct REVs) "
                                 "and seed")
            if len(set(self.labels)) != len(self.labels):
                raise ValueError("pattern.labels: kind draw takes each REV once")
        if self.kind == "random" and (self.weak_fraction is None or self.seed is None):
            raise ValueError("pattern: kind random needs weak_fraction and seed")
        if self.kind == "imperfection" and self.element is None:
            raise ValueError("pattern.element: kind imperfection needs element: [ix, iy]")
        if self.kind == "map" and not self.rows:
            raise ValueError("pattern.rows: kind map needs rows of labels (top row first)")
        return self


class WeakSpotConfig(StrictModel):
    """A weakened element: the one containing the point ``at`` (mesh units, origin at the
    bottom-left corner; a point on an edge between elements belongs to the element above /
    to the right), so that it sits at the same physical place on every mesh; or a region of
    elements about it (``size``)."""
    at: Annotated[List[Annotated[float, Field(allow_inf_nan=False)]],
                  Field(min_length=2, max_length=2)]
    factor: Annotated[float, Field(gt=0, le=1, description=(
        "the element's yield curve (initial, softening and residual) times this"))]
    size: Optional[Annotated[List[Annotated[float, Field(gt=0, allow_inf_nan=False)]],
                             Field(min_length=2, max_length=2)]] = Field(None, description=(
        "[width, height] (mesh units) of a weakened region centred at `at`: every element "
        "whose centre lies strictly inside it, and the one containing `at`; absent: that "
        "element alone. A region of one physical size is the same imperfection on every mesh "
        "(one element shrinks with the mesh, and a regularised band is wider than it)"))


_SOFTENING_KEYS = ("yield_stress", "softening_modulus", "residual_yield_stress")
_PLASTIC_KEYS = _SOFTENING_KEYS + ("weak",)


class MaterialConfig(StrictModel):
    kind: Literal["dem", "linear_elastic", "neo_hookean", "softening_plasticity"] = "dem"
    E: Optional[PosFloat] = None
    nu: Optional[Annotated[float, Field(gt=-1.0, lt=0.5)]] = None
    # softening_plasticity (fem/softening.py): von Mises, sigma_y = max(sy0 - S kappa, s_res)
    yield_stress: Optional[PosFloat] = Field(None, description="initial yield stress sy0 "
                                             "(von Mises equivalent stress)")
    softening_modulus: Optional[Annotated[float, Field(ge=0, allow_inf_nan=False)]] = Field(
        None, description="S >= 0: the yield stress falls by S per unit equivalent plastic "
                          "strain kappa (the hardening modulus is -S); S < 3G")
    residual_yield_stress: Optional[Annotated[float, Field(ge=0, allow_inf_nan=False)]] = Field(
        None, description="the yield stress it softens to, <= yield_stress")
    weak: Optional[WeakSpotConfig] = None

    @model_serializer(mode="wrap")
    def _without_unset_plastic_keys(self, handler):
        # the keys of softening_plasticity are left out where null, so that every other
        # material dumps the text it did before they existed: the config stored in a result
        # (and a resume's comparison with it) stays what it was, bitwise
        data = handler(self)
        return {k: v for k, v in data.items() if not (k in _PLASTIC_KEYS and v is None)}

    @model_validator(mode="after")
    def _params(self):
        if self.kind == "dem":
            if self.E is not None or self.nu is not None:
                raise ValueError("material: E and nu apply to linear_elastic, neo_hookean and "
                                 "softening_plasticity only")
        elif self.E is None or self.nu is None:
            raise ValueError(f"material: kind {self.kind} needs E and nu")
        if self.kind != "softening_plasticity":
            for key in _PLASTIC_KEYS:
                if getattr(self, key) is not None:
                    raise ValueError(f"material.{key} applies to kind softening_plasticity only")
            return self
        for key in _SOFTENING_KEYS:
            if getattr(self, key) is None:
                raise ValueError(f"material.{key}: kind softening_plasticity needs it")
        if self.residual_yield_stress > self.yield_stress:
            raise ValueError(f"material.residual_yield_stress {self.residual_yield_stress:g} "
                             f"must be <= material.yield_stress {self.yield_stress:g}")
        three_g = 3.0 * self.E / (2.0 * (1.0 + self.nu))
        if not self.softening_modulus < three_g:
            raise ValueError(f"material.softening_modulus {self.softening_modulus:g} must be "
                             f"below 3G = {three_g:.4g} (the return map has no unique "
                             "solution beyond)")
        return self


class LoadingConfig(StrictModel):
    confining_pressure: PosFloat = 1.0
    max_axial_strain: Annotated[float, Field(gt=0, lt=0.9)] = 0.08
    platens: Literal["smooth", "rough"] = "smooth"


class DemConfig(DemNumerics):
    """REV numerics at the Gauss points: the shared LE, f_dt, integrator plus the loading rate
    and the relaxation bounds."""
    IN: PosFloat = 1.0e-4
    min_iterations: Annotated[int, Field(ge=0)] = 10000
    max_iterations: Annotated[int, Field(ge=1)] = 200000

    @model_validator(mode="after")
    def _iters(self):
        if self.max_iterations < self.min_iterations:
            raise ValueError("dem.max_iterations must be >= dem.min_iterations")
        return self


class TangentConfig(StrictModel):
    method: Literal[TANGENT_METHODS] = "perturbation_averaged"
    PM: PosFloat = 1.5e-5
    n_steps: Annotated[int, Field(ge=1)] = 10


class LazyConfig(StrictModel):
    """Lazy REVs (``coupling/lazy.py``): which Gauss points may take their stress from a
    predictor of their REV's response instead of a DEM call."""
    threshold: Annotated[float, Field(gt=0, le=0.01, allow_inf_nan=False, description=(
        "accumulated strain since a point's last DEM call (largest principal |strain|) that "
        "sends it to the DEM"))] = 1.0e-4
    ratio_margin: Annotated[float, Field(ge=0, lt=1, description=(
        "a point whose stress ratio q/p is within this fraction of the highest it reached "
        "runs the DEM (it is loading: plastic)"))] = 0.05
    check_every: Annotated[int, Field(ge=1, le=10**6, description=(
        "rows between checks of the predictor against the DEM"))] = 10
    check_share: Annotated[float, Field(gt=0, le=1, description=(
        "of the lazy points, the share a check strains by the DEM"))] = 0.1
    tolerance: Annotated[float, Field(gt=0, allow_inf_nan=False, description=(
        "predictor error |sigma_DEM - sigma_pred| / p above which the threshold halves"))] = 0.02
    operator_strain: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False, description=(
        "a point's predictor operator is recomputed once its REV has been strained by the "
        "DEM through this much since (a condensation costs thousands of DEM steps)"))] = 1.0e-3
    seed: Annotated[int, Field(ge=0)] = 0
    predictor: Literal["elastic", "secant"] = Field("elastic", description=(
        "elastic: the REV's condensed operator, and only points below their highest stress "
        "ratio stay lazy (unloading); secant: that operator corrected after every DEM call to "
        "the response the REV gave (a rank-one update), and every point stays lazy below "
        "threshold, loading ones too (ratio_margin and operator_strain unused; measured "
        "costlier and less accurate than elastic: docs/explicit.md)"))


class ExplicitConfig(StrictModel):
    """The explicit scheme's numerics (``fem/explicit.py`` gives the reasons)."""
    transit_strain: Annotated[float, Field(gt=0, le=0.01, allow_inf_nan=False, description=(
        "axial strain the platen applies while a P wave crosses the specimen (V = "
        "transit_strain x c): how quasi-static the macro problem is"))] = 2.0e-4
    ramp_transits: Annotated[float, Field(ge=0, le=1e4, allow_inf_nan=False, description=(
        "the platen's speed ramps smoothly from rest over this many transit times"))] = 10.0
    damping: Annotated[float, Field(ge=0, lt=1, description=(
        "local non-viscous damping: fraction of each dof's unbalanced force removed "
        "against its velocity"))] = 0.7
    safety: Annotated[float, Field(gt=0, le=2, description=(
        "time step over the stability bound 2/(omega_max sqrt(1 + damping)) of the REVs' "
        "stiffness bound (local damping lowers the central-difference limit): up to 1 is "
        "stable, above it the run may go unstable (allowed, to chart where the scheme "
        "fails)"))] = 0.5
    row_every: Annotated[float, Field(gt=0, le=0.1, description=(
        "axial-strain spacing of the output rows"))] = 5.0e-4
    kinetic_limit: Annotated[float, Field(gt=0, description=(
        "kinetic energy over platen work that stops the run as unstable"))] = 1.0
    max_macro_steps: Annotated[int, Field(ge=1, le=10**9, description=(
        "bound on the run's macro steps: the run stops when it reaches them (a config "
        "estimated beyond config/limits.MAX_MACRO_STEPS is refused before any work)"))] = 10_000_000
    platen_motion: Literal["top", "both"] = Field("top", description=(
        "top: the top platen moves down at V, the bottom stands; both: each moves toward the "
        "other at V/2 (the load enters the specimen from both ends: no end is the loaded one)"))
    damping_frame: Literal["absolute", "affine"] = Field("absolute", description=(
        "what the local damping resists: absolute, each dof's velocity; affine, its velocity "
        "relative to the platens' affine field (a node moving with the platens is not held "
        "back)"))
    rev_stress: Literal["sampled", "rate_free"] = Field("sampled", description=(
        "the stress an REV call returns: sampled, that of its last force evaluation, dashpots "
        "included (as the pure DEM test samples it); rate_free, less the normal dashpot "
        "forces the cell's imposed strain rate drives (their share grows as a call's DEM "
        "steps fall, and lags the macro motion by a step)"))
    stress_window: Annotated[float, Field(ge=0, le=1, description=(
        "each REV call returns the mean stress of this fraction of its last DEM steps (0: the "
        "last step's). Measured not to help: its lag doubles the pre-peak error at 0.5 "
        "(docs/explicit.md)"))] = 0.0
    lazy: Optional[LazyConfig] = Field(None, description=(
        "lazy REVs (off when absent): points strained little since their last DEM call, "
        "and below their highest stress ratio, take the stress of their REV's elastic "
        "operator (coupling/lazy.py)"))


class RegularisationConfig(StrictModel):
    """The second-gradient regularisation (``fem/second_gradient.py``; docs/regularisation.md):
    the added energy ∫ ½ D ∇v ⋮ ∇v + ½ r |v − ∇u|² dA with v the relaxed displacement
    gradient."""
    kind: Literal["none", "second_gradient"] = Field("none", description=(
        "none: the classical continuum (the shipped default); second_gradient: local "
        "second-gradient model with a penalty-relaxed gradient v"))
    D: Optional[Annotated[float, Field(ge=0, allow_inf_nan=False, description=(
        "double-stress modulus (stress x length^2): double stress = D grad v; "
        "sqrt(D / |H|) is the material length a softening modulus H gives"))]] = None
    r: Optional[Annotated[float, Field(gt=0, allow_inf_nan=False, description=(
        "penalty modulus (stress) of |v - grad u|^2; docs/regularisation.md gives the "
        "measured bound (r >= 10 x the material's largest modulus)"))]] = None
    softening: Optional[Annotated[List[PosFloat], Field(min_length=2, max_length=2, description=(
        "[steep, mild]: the REVs' softening moduli |H| (sigma0 units) from their pure DEM "
        "tests, as `femdem plot` tabulates them for a dem_biaxial file (analysis/softening.py): "
        "the scale advice's band width pi sqrt(D/|H|) at its narrowest (steep) and widest "
        "(mild); without, a guess (modulus / 20)"))]] = None

    @model_validator(mode="after")
    def _params(self):
        if self.softening is not None and self.softening[0] < self.softening[1]:
            raise ValueError("fem.regularisation.softening: [steep, mild] needs steep >= mild "
                             f"(got {self.softening[0]:g} < {self.softening[1]:g})")
        if self.kind == "none":
            for key in ("D", "r", "softening"):
                if getattr(self, key) is not None:
                    raise ValueError(f"fem.regularisation.{key} applies to kind "
                                     "second_gradient only")
        else:
            for key in ("D", "r"):
                if getattr(self, key) is None:
                    raise ValueError(f"fem.regularisation.{key}: kind second_gradient needs "
                                     "D and r")
        return self


class FemConfig(StrictModel):
    scheme: Literal["implicit", "explicit"] = Field(
        "implicit", description="implicit: the paper's adaptive Newton (every REV rerun from its "
                                "committed state per iterate); explicit: central differences, "
                                "each REV strained once along its path (SPEC §7b)")
    explicit: ExplicitConfig = ExplicitConfig()
    checkpoint_every: Annotated[float, Field(ge=0, allow_inf_nan=False, description=(
        "seconds between writes of the result file with its checkpoint (and at the end), both "
        "schemes; 0: after every row. A SIGKILL loses at most this much work, which --resume "
        "redoes"))] = 60.0
    tangent: TangentConfig = TangentConfig()
    ED: Optional[PosFloat] = 0.01
    EF: Optional[PosFloat] = None
    max_iterations: Annotated[int, Field(ge=1, le=10000)] = 25
    initial_step: PosFloat = 5.0e-4
    min_step: PosFloat = 5.0e-5
    max_step: PosFloat = 2.0e-3
    acceleration: Literal["none", "aitken"] = Field(
        "none", description="relax modified-Newton corrections (aitken: Irons-Tuck factor; "
                            "fem/newton.py) so a frozen tangent can pass the peak")
    regularisation: RegularisationConfig = RegularisationConfig()

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # kind none is left out of the dump, so the config text a result stores (and what a
        # resume compares) is the one written before the key existed
        data = handler(self)
        if self.regularisation.kind == "none" and isinstance(data, dict):
            data.pop("regularisation", None)
        return data

    @model_validator(mode="after")
    def _steps(self):
        if self.ED is None and self.EF is None:
            raise ValueError("fem: ED and EF cannot both be null (Newton needs a criterion)")
        if not self.min_step <= self.initial_step <= self.max_step:
            raise ValueError("fem: need min_step <= initial_step <= max_step "
                             f"(got {self.min_step}, {self.initial_step}, {self.max_step})")
        return self


class ScaleConfig(StrictModel):
    """What the specimen stands for in grains (optional): lets the tool check that the REVs
    fit the mesh (experiments/advice.py)."""
    grain_diameter: Optional[PosFloat] = Field(None, description="mean grain diameter in "
                                               "mesh length units")


class FemBiaxialConfig(StrictModel):
    name: str
    revs: Optional[Path] = None
    ranking: Optional[Path] = None
    mesh: MeshConfig = MeshConfig()
    pattern: PatternConfig = PatternConfig(kind="homogeneous", labels=["CN-A"])
    material: MaterialConfig = MaterialConfig()
    loading: LoadingConfig = LoadingConfig()
    dem: DemConfig = DemConfig()
    fem: FemConfig = FemConfig()
    executor: ExecutorConfig = ExecutorConfig()
    scale: ScaleConfig = ScaleConfig()

    @model_validator(mode="after")
    def _explicit(self):
        if self.fem.scheme == "explicit" and self.material.kind == "dem" \
                and self.dem.integrator != "verlet":
            raise ValueError("dem.integrator: the explicit scheme runs the verlet (leapfrog) "
                             "integrator only")
        if self.fem.explicit.lazy is not None and (self.fem.scheme != "explicit"
                                                   or self.material.kind != "dem"):
            raise ValueError("fem.explicit.lazy: lazy REVs apply to the explicit scheme with "
                             "material.kind dem only")
        if self.fem.regularisation.softening is not None \
                and self.material.kind == "softening_plasticity":
            raise ValueError("fem.regularisation.softening: the softening law gives its own "
                             "|H| (G S/(3G - S)); leave it out")
        return self

    @field_validator("material")
    @classmethod
    def _weak_in_mesh(cls, m: MaterialConfig, info: ValidationInfo) -> MaterialConfig:
        mesh = info.data.get("mesh")
        if m.weak is not None and mesh is not None:
            x, y = m.weak.at
            if not (0 <= x <= mesh.width and 0 <= y <= mesh.height):
                raise ValueError(f"material.weak.at [{x:g}, {y:g}] is outside the "
                                 f"{mesh.width:g} x {mesh.height:g} specimen")
        return m

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._+-]*", v):
            raise ValueError("name must be letters, digits and . _ + - (it names the result file)")
        return v

    @field_validator("pattern")
    @classmethod
    def _pattern_fits_mesh(cls, p: PatternConfig, info: ValidationInfo) -> PatternConfig:
        mesh = info.data.get("mesh")
        if mesh is None:
            return p
        if p.kind == "imperfection":
            ix, iy = p.element
            if ix >= mesh.nx or iy >= mesh.ny:
                raise ValueError(f"pattern.element [{ix}, {iy}] is outside the {mesh.nx} x {mesh.ny} "
                                 "mesh (need ix < mesh.nx, iy < mesh.ny)")
        if p.kind == "map":
            shape = (len(p.rows), sorted({len(r) for r in p.rows}))
            if shape[0] != mesh.ny or shape[1] != [mesh.nx]:
                raise ValueError(f"pattern.rows must be mesh.ny = {mesh.ny} rows of mesh.nx = {mesh.nx} "
                                 f"labels (got {shape[0]} rows of {shape[1]})")
        return p
