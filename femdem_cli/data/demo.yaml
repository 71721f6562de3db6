# femdem demo: the pipeline at toy size (a few minutes on a laptop).
# generate-revs -> select -> dem-biaxial -> fem-biaxial (FE half alone) -> plot, under `out`.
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
fem_biaxial:                     # the FE half alone, on a verification material (no DEM)
  name: demo-fe-elastic
  mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
  pattern: {kind: homogeneous, labels: [elastic]}
  material: {kind: linear_elastic, E: 400.0, nu: 0.2}
  loading: {confining_pressure: 1.0, max_axial_strain: 0.01, platens: smooth}
  fem: {tangent: {method: perturbation_averaged, n_steps: 10}, ED: 0.01, EF: 0.02, max_iterations: 25,
        initial_step: 5.0e-4, min_step: 5.0e-5, max_step: 2.0e-3}
  executor: {kind: serial, workers: 1}
