# femdem demo: the whole pipeline at toy size, under `out`: generate-revs -> select ->
# dem-biaxial -> FEM×DEM biaxial tests (a homogeneous specimen of the weak REV, with the
# implicit and the explicit scheme; a strong specimen with one weak element) -> a
# min_iterations sweep -> plot.
# Scale: 8 REVs of 100 disks; six pure DEM tests to 4 %; FEM×DEM homogeneous on a 1 x 2 mesh (8
# Gauss points) and with one weak element on a 2 x 4 mesh (32), to 1.2 %; a 3-run sweep on a
# 1 x 2 mesh to 1 %. FEM×DEM numerics as the paper configs' (E_F alone, aitken) but
# IN 1e-3, no minimum of relaxation steps, and E_F 0.02 (the paper's E_F: 100-disk REVs at IN 1e-3
# hold E_F near 1e-2 past the peak). Measured on 2 cores: see README (demo).
out: results/demo
generate:
  count: 8
  n_particles: 100
  seed: 2016
  radius_ratio: 2.5
  distribution: uniform
  pressure: 1.0
  dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
  preparation: {shake_diameters: 50, IN: 1.0e-3, LE: 2, min_iterations: 5000}
  executor: {kind: process, workers: 2}
dem_biaxial:
  labels: [PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]
  IN: 1.0e-3
  max_axial_strain: 0.04
  sample_every: 5.0e-4
  lateral: constant_stress
  executor: {kind: process, workers: 2}
fem_homogeneous:
  name: demo-homogeneous
  mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
  pattern: {kind: homogeneous, labels: [weak]}
  material: {kind: dem}
  loading: {confining_pressure: 1.0, max_axial_strain: 0.012, platens: smooth}
  # min_iterations 0: every call ends at its first equilibrium check (docs/scale.md)
  dem: {IN: 1.0e-3, LE: 2, min_iterations: 0, max_iterations: 50000, f_dt: 0.1, integrator: verlet}
  fem: {tangent: {method: perturbation_averaged, PM: 1.0e-4, n_steps: 3}, ED: null, EF: 0.02,
        max_iterations: 25, initial_step: 1.0e-3, min_step: 5.0e-5, max_step: 4.0e-3,
        acceleration: aitken}
  executor: {kind: process, workers: 2}
fem_explicit:
  # the homogeneous specimen again with the explicit scheme (central differences, each REV
  # strained once per macro step): `femdem plot` draws both on one figure (compare_schemes_*)
  name: demo-explicit
  mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
  pattern: {kind: homogeneous, labels: [weak]}
  material: {kind: dem}
  loading: {confining_pressure: 1.0, max_axial_strain: 0.012, platens: smooth}
  dem: {IN: 1.0e-3, f_dt: 0.1, integrator: verlet}   # no relaxation: LE, min_iterations unused
  fem:
    scheme: explicit
    explicit: {transit_strain: 2.5e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
               row_every: 5.0e-4}
  executor: {kind: process, workers: 2}
fem_imperfection:
  name: demo-imperfection
  mesh: {width: 1.0, height: 2.0, nx: 2, ny: 4}
  pattern: {kind: imperfection, labels: [strong, weak], element: [0, 1]}
  material: {kind: dem}
  loading: {confining_pressure: 1.0, max_axial_strain: 0.012, platens: smooth}
  dem: {IN: 1.0e-3, LE: 2, min_iterations: 0, max_iterations: 50000, f_dt: 0.1, integrator: verlet}
  fem: {tangent: {method: perturbation_averaged, PM: 1.0e-4, n_steps: 3}, ED: null, EF: 0.02,
        max_iterations: 25, initial_step: 1.0e-3, min_step: 5.0e-5, max_step: 4.0e-3,
        acceleration: aitken}
  executor: {kind: process, workers: 2}
sweep:
  name: demo-min-iterations
  experiment: fem-biaxial
  base:
    name: demo-sweep
    mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
    pattern: {kind: homogeneous, labels: [weak]}
    material: {kind: dem}
    loading: {confining_pressure: 1.0, max_axial_strain: 0.01, platens: smooth}
    dem: {IN: 1.0e-3, LE: 2, min_iterations: 0, max_iterations: 50000, f_dt: 0.1, integrator: verlet}
    fem: {tangent: {method: perturbation_averaged, PM: 1.0e-4, n_steps: 3}, ED: null, EF: 0.02,
          max_iterations: 25, initial_step: 1.0e-3, min_step: 5.0e-5, max_step: 4.0e-3,
          acceleration: aitken}
    executor: {kind: process, workers: 2}
  grid: {dem.min_iterations: [0, 1000]}
  reference: {name: reference, set: {dem.min_iterations: 3000}}
