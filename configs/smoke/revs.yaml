# A handful of small assemblies for tests and CI.
# Scale: 6 REVs x 40 disks: seconds once numba has compiled (a cold cache adds a minute or two).
count: 6
n_particles: 40
seed: 7
radius_ratio: 2.5
distribution: uniform
pressure: 1.0
dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
preparation: {shake_diameters: 20, IN: 1.0e-3, LE: 2, min_iterations: 2000}
executor: {kind: serial, workers: 1}
