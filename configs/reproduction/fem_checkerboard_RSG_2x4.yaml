# REPRODUCTION run (docs/reproduction.md, Fig. 11): paper fem_checkerboard_RSG.yaml on a 2 x 4 mesh
# (32 Gauss points) instead of 5 x 10, to 2 % instead of 8 %, and dem.min_iterations 0 instead of
# 10 000 (docs/scale.md and the min_iterations sweep). Everything else is the paper's (Table A.4)
# but the convergence criterion (see fem).
# Scale: 32 Gauss points x 400 disks to 2 %: a few 1e10 particle-steps; wall time measured in docs/reproduction.md.
name: repro-checkerboard-RSG-2x4
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# [strong, weak] = [RS-A, RS-B] by our pure DEM peaks (configs/paper/dem_biaxial.yaml); the paper's
# pairs may rank the other way (its weak: PF-B, CN-A, RS-A).
pattern: {kind: checkerboard, labels: [RS-A, RS-B]}
mesh: {width: 1.0, height: 2.0, nx: 2, ny: 4}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.02, platens: smooth}
dem: {IN: 1.0e-4, LE: 2, min_iterations: 0, max_iterations: 200000, f_dt: 0.1, integrator: verlet}
fem: {tangent: {method: perturbation_averaged, PM: 1.5e-5, n_steps: 10},
      # ours, not Table A.4's ED 0.01 | EF NA: at the peak an REV's stress answers the
      # iterate's strain by jumps (slip events) that keep E_D above 0.01 whatever the step
      # (measured: every run stopped there at the minimum step); E_F's floor is 1e-3
      ED: null, EF: 0.005, max_iterations: 25,
      initial_step: 5.0e-4, min_step: 5.0e-5, max_step: 2.0e-3,
      acceleration: aitken}   # ours too: relaxed corrections (fem/newton.py)
executor: {kind: process, workers: 2}
