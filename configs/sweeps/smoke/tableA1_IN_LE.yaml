# Smoke version of Table A.1 (IN x LE): the smoke FEM×DEM problem (1 x 2 mesh of 40-disk REVs,
# 0.4 %). Scale: 4 runs of about 1e7-1e8 particle-steps (seconds each).
name: smoke-tableA1
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
grid:
  dem.IN: [2.0e-3, 1.0e-3]
  dem.LE: [1, 2]
reference: IN=0.001,LE=2
