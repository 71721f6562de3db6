# Table III PF question (docs/pf_question.md): (a) friction mu = 0.2 during compaction and hold (test friction stays 0.5).
# The first 10 of the paper population (SeedSequence(2016).spawn(k), same for any count).
# Scale: 10 REVs x 400 disks (6 for the slow variants): about 10 s an REV on one core.
count: 10
n_particles: 400
seed: 2016
radius_ratio: 2.5
distribution: uniform
pressure: 1.0
dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
preparation: {shake_diameters: 100, IN: 1.0e-3, LE: 2, friction: 0.2}
executor: {kind: serial, workers: 1}
