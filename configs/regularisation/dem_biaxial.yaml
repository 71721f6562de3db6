# The pure DEM tests of the study's weak and strong REVs at the FEM×DEM runs' IN (their peaks,
# and the post-peak softening that sets D: docs/regularisation.md).
# Scale: two pure DEM tests of 100-disk REVs to 4 % at IN 1e-4 (2.7e7 particle-steps each): 1 s each.
revs: results/regularisation/selected.h5
labels: [CN-A, CN-B]
IN: 1.0e-4
max_axial_strain: 0.04
sample_every: 2.0e-4
lateral: constant_stress
dem: {f_dt: 0.1, integrator: verlet}
executor: {kind: process, workers: 2}
