# Paper Table A.1 on CN-A: IN x LE, to 2 % axial strain, 5 x 10 mesh of 400-disk REVs.
# Scale: 4 runs of about 3e11 particle-steps each (LE 4 more): about an hour a run on 2 cores;
# the reduced version (configs/sweeps/reduced/) is what docs/reproduction.md ran.
name: tableA1-CN-A
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_CN-A.yaml
set: {loading.max_axial_strain: 0.02}
grid:
  dem.IN: [1.0e-3, 1.0e-4]
  dem.LE: [2, 4]
reference: IN=0.0001,LE=4
