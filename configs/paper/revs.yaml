# Paper section 3.2, Table II: more than 20 REVs of 400 disks (we make 24).
# Scale: 24 REVs x 400 disks; measured 60 s on 2 cores (quiet AMD EPYC, 2026-12-18; 7 min 18 s
# on a shared machine the day before).
count: 24
n_particles: 400
seed: 2016
radius_ratio: 2.5
distribution: uniform
pressure: 1.0                    # P = sigma_0
dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
preparation: {shake_diameters: 100, IN: 1.0e-3, LE: 2}
executor: {kind: process, workers: 2}
