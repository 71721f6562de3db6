# Toy-size biaxial test for tests and CI: fast loading, 1% strain.
# Scale: 2 tests of 40 disks to 1 % (about 1e6 particle-steps each): well under a second each.
revs: results/smoke/selected.h5
labels: [PF-A, CN-B]
IN: 1.0e-3
max_axial_strain: 0.01
sample_every: 2.0e-4
lateral: constant_stress
dem: {LE: 2, f_dt: 0.1, integrator: verlet}
executor: {kind: serial, workers: 1}
