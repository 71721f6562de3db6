# Finite-element biaxial test with a linear elastic verification law (no DEM): seconds.
# E is of the order of a 400-disk REV's initial modulus at kappa = 1000 (a few hundred P).
# Scale: no DEM; a 5 x 10 mesh, a few steps: about a second.
name: smoke-fe-elastic
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
pattern: {kind: homogeneous, labels: [elastic]}
material: {kind: linear_elastic, E: 400.0, nu: 0.2}
loading: {confining_pressure: 1.0, max_axial_strain: 0.01, platens: smooth}
fem: {tangent: {method: perturbation_averaged, PM: 1.5e-5, n_steps: 10},
      ED: 0.01, EF: 0.02, max_iterations: 25,
      initial_step: 5.0e-4, min_step: 5.0e-5, max_step: 2.0e-3}
executor: {kind: serial, workers: 1}
