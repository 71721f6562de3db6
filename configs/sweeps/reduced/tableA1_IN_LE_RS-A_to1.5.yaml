# REDUCED and SHORTENED: configs/sweeps/reduced/tableA1_IN_LE_RS-A.yaml (Table A.1: IN x LE on a
# 1 x 2 mesh of the paper's 400-disk REVs, paper numerics with the 10 000-step minimum) to
# 1.5 % instead of 2 %: just past RS-A's peak. Past it the implicit steps shrink to the minimum
# (5e-5 of displacement) and a run to 2 % takes 30 min or more; this one fits a session.
# Scale: 4 runs of 8 Gauss points, a few minutes each on 2 cores (measured in docs/reproduction.md).
name: tableA1-RS-A-reduced-to1.5
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.015}
grid:
  dem.IN: [1.0e-3, 1.0e-4]
  dem.LE: [2, 4]
reference: IN=0.0001,LE=4
