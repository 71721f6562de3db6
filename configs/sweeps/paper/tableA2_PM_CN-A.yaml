# Paper Table A.2 on CN-A: perturbation magnitude PM, to 0.4 % axial strain (about 15 steps),
# 5 x 10 mesh of 400-disk REVs. Scale: 3 runs of about 6e10 particle-steps.
name: tableA2-CN-A
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_CN-A.yaml
set: {loading.max_axial_strain: 0.004}
grid:
  fem.tangent.PM: [5.0e-6, 1.0e-5, 1.5e-5]
reference: PM=1.5e-05
