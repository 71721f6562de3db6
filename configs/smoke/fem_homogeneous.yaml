# FEM×DEM at toy scale (seconds): a 1 x 2 mesh of 8 Gauss points, each a 40-disk REV, to 0.4 %.
# REVs from --revs (a selected.h5 of configs/smoke/revs.yaml):
#   femdem generate-revs configs/smoke/revs.yaml --out results/smoke/revs.h5
#   femdem select results/smoke/revs.h5 --out results/smoke/selected.h5
#   femdem fem-biaxial configs/smoke/fem_homogeneous.yaml --revs results/smoke/selected.h5
# Scale: 8 Gauss points x 40 disks to 0.4 %: about 1.5e7 particle-steps, a few seconds.
name: smoke-homogeneous
revs: results/smoke/selected.h5
mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
pattern: {kind: homogeneous, labels: [CN-A]}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.004, platens: smooth}
dem: {IN: 1.0e-3, LE: 1, min_iterations: 500, max_iterations: 20000, f_dt: 0.1, integrator: verlet}
fem: {tangent: {method: perturbation_averaged, PM: 1.0e-4, n_steps: 3},
      ED: 0.01, EF: null, max_iterations: 25,
      initial_step: 1.0e-3, min_step: 1.0e-4, max_step: 2.0e-3}
executor: {kind: serial, workers: 1}
