# REDUCED (what docs/reproduction.md ran): a 1 x 2 mesh of 8 Gauss points instead of 5 x 10
# (a homogeneous specimen with smooth platens deforms uniformly until it localises, so the
# global response is the same at 1/25 of the cost).
# Paper Table A.1 on CN-A: IN x LE, to 2 % axial strain, 5 x 10 mesh of 400-disk REVs.
# Scale: 4 runs of about 3e11 particle-steps each (LE 4 more): about an hour a run on 2 cores;
# the reduced version (configs/sweeps/reduced/) is what docs/reproduction.md ran.
name: tableA1-CN-A-reduced
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_CN-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.02}
grid:
  dem.IN: [1.0e-3, 1.0e-4]
  dem.LE: [2, 4]
reference: IN=0.0001,LE=4
