# Smoke version of the min_iterations sweep: smoke FEM×DEM problem, 0.4 %; reference 2000.
# Scale: 4 runs of 1e7-1e8 particle-steps (seconds each).
name: smoke-min-iterations
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
grid:
  dem.min_iterations: [0, 200, 500]
reference: {name: reference, set: {dem.min_iterations: 2000}}
