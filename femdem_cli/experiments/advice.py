"""Model no more than a scene needs: warnings for work a config asks for that cannot change its
answer, or that its answer cannot resolve. Each threshold is a measurement (docs/scale.md):

* ``pm``: a perturbed tangent divides a stress change by PM. Two calls that both end "in
  equilibrium" differ by up to NOISE = 4e-6 σ0 (the largest of the six paper REVs at LE 1–3,
  at rest and after 0.2 % compression; ``benchmarks/stress_noise.py``) and the REVs' axial
  stiffness is at least E_MIN = 700 σ0, so a PM below 10 NOISE / E_MIN ≈ 6e-8 measures noise.
* ``min_iterations`` (at run time): the share of the DEM steps that only ``dem.min_iterations``
  asked for — relaxation past the first equilibrium check of calls that were in equilibrium
  there. The same benchmark ends a load step's call at its first check and after the paper's
  10 000 steps: the REV stresses differ by at most 4.3e-5 σ0 (q/σ0 resolution of a
  FEM×DEM curve: 1e-2); the min_iterations sweep measures the effect on the global curve.
  It warns once, after the first converged step, when that share is at least half.
* ``sampling`` (dem-biaxial): a ``sample_every`` below the axial strain of one DEM time step
  samples every step at most: finer sampling cannot be kept.
* ``scale`` (``scale.grain_diameter`` given): an REV wider than half an element (the share of
  one of its 2 × 2 Gauss points) is not a material point of that mesh — the mesh cannot
  resolve it; and when the REVs hold more grains in all than a direct DEM of the specimen
  would, FEM×DEM models more than the scene.
* ``fem.regularisation.r``: the penalty relaxes v = ∇u, and a softening zone of tangent H is
  then narrower by √(1 − |H|/r) (docs/regularisation.md; measured on the 1D bar,
  ``benchmarks/second_gradient_bar.py``: −2.1 % at r = 20 |H|, −0.8 % at 40 |H|, −0.2 % at
  100 |H|; the run fails at r = |H|). It warns when r < PENALTY_OVER_H |H| (width off by more
  than 1 %), |H| the softening law's shear tangent G S/(3G − S), or, for a law whose softening
  the config does not give, its elastic modulus over SOFT_SHARE (an REV's axial stiffness is
  at least E_MIN σ0; λ + 2μ for the elastic laws). A warning, not an error: a weaker penalty
  is still a well-posed (micromorphic) model, only not the second-gradient one.
* ``fem.regularisation.D``: the band's FWHM π √(D/|H|) must span BAND_ELEMENTS (2) elements
  (measured: two widen it by 10 %, one leaves a diffuse X on 5 × 10) and fit in the specimen's
  width (no band otherwise): :func:`band_width_warning`. With ``fem.regularisation.softening``
  [steep, mild] (the REVs' moduli from their pure DEM tests, ``analysis/softening.py``) the
  first uses the steep |H| (a band forms at its narrowest), the second the mild one (it widens
  as the REVs flatten); the penalty's warning the steep one.
"""

from __future__ import annotations

import math

NOISE = 4.0e-6
E_MIN = 700.0
PM_FLOOR = 10 * NOISE / E_MIN
FORCED_SHARE = 0.5
STEP_DRIFT = 4.3e-5
PF = 0.85  # packing fraction of the paper REVs (0.847 ± 0.002)
PENALTY_OVER_H = 50.0
BAND_ELEMENTS = 2.0    # elements a regularised band's FWHM must span (docs/regularisation.md)
SOFT_SHARE = 20.0      # |H| assumed ≤ modulus / SOFT_SHARE where the config gives no H
PERTURBATION = ("perturbation_averaged", "perturbation_every_step",
                "perturbation_every_iteration", "elastic")


def fem_config_warnings(cfg, rev_grains: int | None = None) -> list[str]:
    """Warnings a fem-biaxial config earns before it runs. ``rev_grains``: the REVs' largest
    grain count (for the scale check, at the paper population's packing fraction PF)."""
    out = []
    if cfg.material.kind != "dem":
        return out
    t = cfg.fem.tangent
    if t.method in PERTURBATION and t.PM < PM_FLOOR:
        out.append(f"fem.tangent.PM = {t.PM:g}: a perturbation this small moves an REV's stress "
                   f"by about {t.PM * E_MIN:.1g} σ0, within ten times the stress noise of REVs "
                   f"in equilibrium ({NOISE:g} σ0): the tangent would be noise; use PM >= "
                   f"{PM_FLOOR:.0e} (the paper's 1.5e-5 is far above)")
    d = getattr(getattr(cfg, "scale", None), "grain_diameter", None)
    if d is not None and rev_grains:
        out += _scale_warnings(cfg, d, rev_grains, PF)
    return out


def _scale_warnings(cfg, d: float, grains: int, pf: float) -> list[str]:
    m = cfg.mesh
    grain_area = math.pi * d * d / 4.0          # grains of mean diameter d (SPEC §4 scaling)
    rev_side = math.sqrt(grains * grain_area / pf)
    point = 0.5 * min(m.width / m.nx, m.height / m.ny)
    out = []
    if rev_side > point:
        out.append(f"scale: an REV of {grains} grains of diameter {d:g} is {rev_side:.3g} wide, "
                   f"more than the {point:.3g} a Gauss point of the {m.nx} x {m.ny} mesh stands "
                   "for: the mesh cannot resolve the REV (no scale separation); refine the "
                   "scale assumption or use fewer elements")
    direct = pf * m.width * m.height / grain_area
    total = 4 * m.nx * m.ny * grains
    if total > direct:
        out.append(f"scale: the {4 * m.nx * m.ny} REVs hold {total} grains, more than the "
                   f"{direct:.0f} a direct DEM of the {m.width:g} x {m.height:g} specimen "
                   "would: FEM×DEM models more than this scene needs")
    return out


def min_iterations_warning(cfg, law) -> str | None:
    """After a converged step: the warning about ``dem.min_iterations``, if it is due."""
    cost = law.cost()
    total, forced = cost.particle_steps, cost.forced_particle_steps
    if total <= 0 or forced < FORCED_SHARE * total:
        return None
    return (f"dem.min_iterations = {cfg.dem.min_iterations}: {forced / total:.0%} of the DEM "
            f"steps so far ({cost.calls} REV calls) were relaxation only the "
            f"minimum asked for: the calls were in equilibrium (LE {cfg.dem.LE}) at their first "
            f"check. Ending a call there moved REV stresses by at most {STEP_DRIFT:g} σ0 "
            "(docs/scale.md, with the min_iterations sweep's effect on q/σ0); a lower "
            "dem.min_iterations would cost about that much less")


def sampling_warning(sample_every: float, strain_per_step: float) -> str | None:
    """dem-biaxial: ``sample_every`` finer than one DEM time step's axial strain."""
    if sample_every >= strain_per_step:
        return None
    return (f"sample_every = {sample_every:g} is below the axial strain of one DEM time step "
            f"({strain_per_step:.3g}): a curve keeps at most one sample a step, so it holds no "
            f"more points than sample_every = {strain_per_step:.3g} would give")


def _softening_tangent(cfg, which: str = "steep") -> tuple[float, str]:
    """(|H|, what it is) for the regularisation's warnings: the softening law's shear tangent;
    for another law the config's ``fem.regularisation.softening`` [steep, mild] (``which``),
    the REVs' measured moduli; else a modulus over SOFT_SHARE."""
    m = cfg.material
    given = cfg.fem.regularisation.softening
    if m.kind == "softening_plasticity":
        g = m.E / (2.0 * (1.0 + m.nu))
        h = g * m.softening_modulus / (3.0 * g - m.softening_modulus)
        what = f"the softening law's shear tangent |H| = G S/(3G - S) = {h:.4g}"
    elif given is not None:
        h = given[0] if which == "steep" else given[1]
        what = f"fem.regularisation.softening's {which} |H| = {h:g}"
    else:
        if m.kind == "dem":
            modulus = E_MIN * cfg.loading.confining_pressure
            what = f"an REV's axial stiffness (at least {E_MIN:g} sigma0)"
        else:
            modulus = m.E * (1 - m.nu) / ((1 + m.nu) * (1 - 2 * m.nu))
            what = f"the law's modulus lambda + 2 mu = {modulus:.4g}"
        h = modulus / SOFT_SHARE
        what = f"{what} / {SOFT_SHARE:g}, the softening it may show"
    return h, what


def penalty_warning(cfg) -> str | None:
    """The warning for a penalty ``fem.regularisation.r`` too small to enforce v = ∇u."""
    reg = cfg.fem.regularisation
    if reg.kind == "none":
        return None
    h, what = _softening_tangent(cfg)
    bound = PENALTY_OVER_H * h
    if reg.r >= bound:
        return None
    return (f"fem.regularisation.r = {reg.r:g} is below {bound:.4g} = {PENALTY_OVER_H:g} x "
            f"{what}: the penalty under-enforces v = grad u and a band is narrower by about "
            f"{100 * (1 - math.sqrt(max(0.0, 1 - h / reg.r))):.2g} % "
            "(docs/regularisation.md); raise r")


def band_width_warning(cfg) -> str | None:
    """The warning for a ``fem.regularisation.D`` whose band the mesh cannot resolve or the
    specimen cannot hold: the linearised band's FWHM π √(D/|H|) (docs/regularisation.md, the
    bar's closed form for |H| ≪ E) under BAND_ELEMENTS elements of the mesh (measured: two
    elements across it widen the band by 10 %, one gives a diffuse X on 5 × 10), or over the
    specimen's width (no band: the whole specimen softens together)."""
    reg = cfg.fem.regularisation
    if reg.kind == "none":
        return None
    h, what = _softening_tangent(cfg, "steep")
    fwhm = math.pi * math.sqrt(reg.D / h)
    mc = cfg.mesh
    size = max(mc.width / mc.nx, mc.height / mc.ny)
    if fwhm < BAND_ELEMENTS * size:
        return (f"fem.regularisation.D = {reg.D:g} gives a band of width about {fwhm:.3g} "
                f"(pi sqrt(D/|H|), |H| from {what}), under {BAND_ELEMENTS:g} elements of "
                f"this mesh ({size:.3g} each): the mesh, not D, sets it; refine the mesh or "
                "raise D (docs/regularisation.md)")
    h, what = _softening_tangent(cfg, "mild")
    fwhm = math.pi * math.sqrt(reg.D / h)
    if fwhm > mc.width:
        return (f"fem.regularisation.D = {reg.D:g} gives a band of width about {fwhm:.3g} "
                f"(pi sqrt(D/|H|), |H| from {what}), wider than the specimen ({mc.width:g}): "
                "no band can form; lower D (docs/regularisation.md)")
    return None
