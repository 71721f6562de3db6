# Tangent operator methods (SPEC §6) on one FEM×DEM problem: RS-A to 1 %, 5 x 10 mesh of
# 400-disk REVs; the reference is full Newton with the perturbed tangent at every iteration.
# Scale: 6 runs of 1e11-1e12 particle-steps (every_iteration the most).
name: tangent-RS-A
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {loading.max_axial_strain: 0.01}
grid:
  fem.tangent.method: [perturbation_averaged, perturbation_every_step, contact_stiffness,
                       condensed, elastic]
reference: {name: every_iteration, set: {fem.tangent.method: perturbation_every_iteration}}
