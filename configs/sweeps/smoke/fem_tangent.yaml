# Smoke tangent-method sweep on the smoke FEM×DEM problem (a 1 x 2 mesh of 40-disk REVs, 0.4 %).
# Scale: about 1e7-1e8 particle-steps per run: tens of seconds each.
name: smoke-fem-tangent
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
grid:
  fem.tangent.method: [perturbation_averaged, contact_stiffness, elastic]
reference: {name: reference, set: {fem.tangent.method: perturbation_every_step, fem.ED: 0.003}}
