# Implicit (the paper's Newton, shipped smoke numerics) against explicit runs of the same smoke
# specimen on one Pareto chart (cost in particle-steps against the error of q/sigma0).
# Reference: the slowest explicit run (continuous loading at dem.IN, as the pure DEM test).
# Scale: 5 runs of 1e6-1.4e7 particle-steps (seconds each).
name: smoke-implicit-explicit
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
runs:
  - {name: implicit, set: {}}
  - {name: implicit-EF-0.005, set: {fem.ED: null, fem.EF: 0.005}}
  - {name: explicit-1e-3, set: {fem.scheme: explicit, fem.explicit.transit_strain: 1.0e-3, fem.explicit.row_every: 2.5e-4}}
  - {name: explicit-3e-4, set: {fem.scheme: explicit, fem.explicit.transit_strain: 3.0e-4, fem.explicit.row_every: 2.5e-4}}
reference: {name: explicit-1e-4, set: {fem.scheme: explicit, fem.explicit.transit_strain: 1.0e-4, fem.explicit.row_every: 2.5e-4}}
