# REDUCED (what docs/reproduction.md ran): a 1 x 2 mesh of 8 Gauss points instead of 5 x 10
# (a homogeneous specimen with smooth platens deforms uniformly until it localises, so the
# global response is the same at 1/25 of the cost).
# Paper Table A.2 on RS-A: perturbation magnitude PM, to 0.4 % axial strain (about 15 steps),
# 5 x 10 mesh of 400-disk REVs. Scale: 3 runs of about 6e10 particle-steps.
name: tableA2-RS-A-reduced
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.004}
grid:
  fem.tangent.PM: [5.0e-6, 1.0e-5, 1.5e-5]
reference: PM=1.5e-05
