# The pure DEM tests of the twelve REVs that fem_draw12.yaml draws from (000-011 of
# configs/paper/revs.yaml; the same test as configs/paper/dem_biaxial.yaml): their spread, and
# the DEM strength of the REVs a band of the draw passes through (femdem plot: compare_revsets).
# Scale: 12 tests of 400 disks to 8 % (about 1.2e9 particle-steps each); about 2 min on 2 cores.
revs: results/paper/revs.h5
labels: ["000", "001", "002", "003", "004", "005", "006", "007", "008", "009", "010", "011"]
IN: 1.0e-4
max_axial_strain: 0.08
sample_every: 1.0e-4
lateral: constant_stress
dem: {LE: 2, f_dt: 0.1, integrator: verlet}
executor: {kind: process, workers: 2}
