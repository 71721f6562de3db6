# REDUCED (what docs/reproduction.md ran): a 1 x 2 mesh of 8 Gauss points instead of 5 x 10
# (a homogeneous specimen with smooth platens deforms uniformly until it localises, so the
# global response is the same at 1/25 of the cost).
# Tangent operator methods (SPEC §6) on one FEM×DEM problem: RS-A to 1 %, 5 x 10 mesh of
# 400-disk REVs; the reference is full Newton with the perturbed tangent at every iteration.
# Scale: 6 runs of 1e11-1e12 particle-steps (every_iteration the most).
name: tangent-RS-A-reduced
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.01}
grid:
  fem.tangent.method: [perturbation_averaged, perturbation_every_step, contact_stiffness,
                       condensed, elastic]
reference: {name: every_iteration, set: {fem.tangent.method: perturbation_every_iteration}}
