# Paper section 5.1, Fig. 5: the six selected REVs, IN = 1e-4, to 8% axial strain.
# Scale: 6 tests of 400 disks to 8 % (about 1.2e9 particle-steps each); measured 24 s on 2 cores
# (quiet AMD EPYC, 2026-12-18; 98 s on a shared machine before).
revs: results/paper/selected.h5
labels: [PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]
IN: 1.0e-4
max_axial_strain: 0.08
sample_every: 1.0e-4
lateral: constant_stress
dem: {LE: 2, f_dt: 0.1, integrator: verlet}
executor: {kind: process, workers: 2}
