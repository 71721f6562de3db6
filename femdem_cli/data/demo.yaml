# femdem demo: the pipeline at toy size (a few minutes on a laptop).
# generate-revs -> select -> dem-biaxial -> plot, all written under `out`.
out: results/demo
generate:
  count: 8
  n_particles: 100
  seed: 2016
  radius_ratio: 2.5
  distribution: uniform
  pressure: 1.0
  dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
  preparation: {shake_diameters: 100, IN: 1.0e-3, LE: 2}
  executor: {kind: process, workers: 2}
dem_biaxial:
  labels: [PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]
  IN: 2.0e-4
  max_axial_strain: 0.06
  sample_every: 5.0e-4
  lateral: constant_stress
  executor: {kind: process, workers: 2}
