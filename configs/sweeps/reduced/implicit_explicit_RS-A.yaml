# REDUCED: implicit (the paper's scheme, shipped numerics: E_F 0.005 + aitken, 10 000-step
# minimum) against explicit runs of the same homogeneous RS-A specimen (1 x 2 mesh) to 1.5 %,
# on one Pareto chart. Reference: the slowest explicit run (continuous loading at dem.IN, as the
# pure DEM test: the implicit scheme's relaxation to LE is a difference of model, which the
# chart shows as error).
# Scale: implicit about 2e10 particle-steps (12 min on 2 cores), explicit 5e8-1e9 each.
name: implicit-explicit-RS-A-reduced
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.015}
runs:
  - {name: implicit, set: {}}
  - {name: implicit-min0, set: {dem.min_iterations: 0}}
  - {name: explicit-5e-4, set: {fem.scheme: explicit, fem.explicit.transit_strain: 5.0e-4, fem.explicit.row_every: 2.5e-4}}
  - {name: explicit-2e-4, set: {fem.scheme: explicit, fem.explicit.transit_strain: 2.0e-4, fem.explicit.row_every: 2.5e-4}}
reference: {name: explicit-5e-5, set: {fem.scheme: explicit, fem.explicit.transit_strain: 5.0e-5, fem.explicit.row_every: 2.5e-4}}
