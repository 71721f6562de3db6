# Finite-strain check: compressible neo-Hookean law, rough platens (barrelling), full Newton.
# Scale: no DEM; a 5 x 10 mesh, a few steps: about a second.
name: smoke-fe-neo-hookean
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
pattern: {kind: checkerboard, labels: [strong, weak]}
material: {kind: neo_hookean, E: 400.0, nu: 0.3}
loading: {confining_pressure: 1.0, max_axial_strain: 0.05, platens: rough}
fem: {tangent: {method: perturbation_every_iteration, PM: 1.5e-5, n_steps: 10},
      ED: 1.0e-6, EF: 1.0e-6, max_iterations: 15,
      initial_step: 5.0e-3, min_step: 5.0e-5, max_step: 2.0e-2}
executor: {kind: serial, workers: 1}
