# REDUCED (what docs/reproduction.md ran): a 1 x 2 mesh of 8 Gauss points instead of 5 x 10
# (a homogeneous specimen with smooth platens deforms uniformly until it localises, so the
# global response is the same at 1/25 of the cost).
# What the paper's 10 000-step minimum of DEM per REV call buys (Table A.4 uses it): FEM×DEM on
# RS-A with dem.min_iterations from 10 000 down to 0 (LE 2 alone ends each call), to 2 % (reduced: 1.2 %, before the peak),
# 5 x 10 mesh of 400-disk REVs. Reference: the paper's 10 000. Scale: up to 3e11
# particle-steps a run (the 10 000 run); the reduced version is what was measured.
name: min-iterations-RS-A-reduced
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.012}
grid:
  dem.min_iterations: [10000, 3000, 1000, 300, 0]
reference: min_iterations=10000
