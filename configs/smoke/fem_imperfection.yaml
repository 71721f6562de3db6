# FEM×DEM imperfection at toy scale (seconds): a 2 x 3 mesh (24 Gauss points of 40-disk REVs),
# one CN-A element in CN-B, to 0.4 %.
# REVs from --revs (a selected.h5 of configs/smoke/revs.yaml):
#   femdem generate-revs configs/smoke/revs.yaml --out results/smoke/revs.h5
#   femdem select results/smoke/revs.h5 --out results/smoke/selected.h5
#   femdem fem-biaxial configs/smoke/fem_imperfection.yaml --revs results/smoke/selected.h5
# Scale: 24 Gauss points x 40 disks to 0.4 %: about 5e7 particle-steps, seconds.
name: smoke-imperfection
revs: results/smoke/selected.h5
mesh: {width: 1.0, height: 2.0, nx: 2, ny: 3}
pattern: {kind: imperfection, labels: [CN-B, CN-A], element: [0, 1]}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.004, platens: smooth}
dem: {IN: 1.0e-3, LE: 1, min_iterations: 500, max_iterations: 20000, f_dt: 0.1, integrator: verlet}
fem: {tangent: {method: perturbation_averaged, PM: 1.0e-4, n_steps: 3},
      ED: 0.01, EF: null, max_iterations: 25,
      initial_step: 1.0e-3, min_step: 1.0e-4, max_step: 2.0e-3}
executor: {kind: serial, workers: 1}
