# Explicit FEM×DEM at toy scale (seconds): the smoke homogeneous specimen (1 x 2 mesh, 8 Gauss
# points of 40-disk REVs) with fem.scheme explicit, to 0.4 % (SPEC §7b).
#   femdem fem-biaxial configs/smoke/fem_explicit.yaml --revs results/smoke/selected.h5
# Scale: 8 Gauss points x 40 disks to 0.4 %: about 1e6 particle-steps, seconds.
name: smoke-explicit
revs: results/smoke/selected.h5
mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
pattern: {kind: homogeneous, labels: [CN-A]}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.004, platens: smooth}
dem: {IN: 1.0e-3, f_dt: 0.1, integrator: verlet}
fem:
  scheme: explicit
  explicit: {transit_strain: 1.0e-3, ramp_transits: 5, damping: 0.7, safety: 0.5, row_every: 2.5e-4}
executor: {kind: serial, workers: 1}
