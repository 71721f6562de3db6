# Smoke version of Table A.2 (perturbation magnitude): smoke FEM×DEM problem, 0.4 %.
# Scale: 3 runs of about 1e7 particle-steps (seconds each).
name: smoke-tableA2
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
grid:
  fem.tangent.PM: [5.0e-5, 1.0e-4, 2.0e-4]
reference: PM=0.0001
