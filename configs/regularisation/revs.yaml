# The 100-disk REVs of the FEM×DEM regularisation study (docs/regularisation.md): the demo's
# population (configs/demo.yaml, generate), so the study runs in tens of minutes on 2 cores
# where 400-disk REVs take hours on 10 x 20 (issue 28: "do the whole FEM×DEM study with
# 100-disk REVs on every mesh and say so").
# Scale: 8 REVs of 100 disks, 4.5 s on 2 cores (with select and dem_biaxial.yaml: 11 s).
count: 8
n_particles: 100
seed: 2016
radius_ratio: 2.5
distribution: uniform
pressure: 1.0
dem: {kappa: 1000, kt_over_kn: 1.0, friction: 0.5, damping: 0.95, density: 1.0, f_dt: 0.1, integrator: verlet}
preparation: {shake_diameters: 50, IN: 1.0e-3, LE: 2, min_iterations: 5000}
executor: {kind: process, workers: 2}
