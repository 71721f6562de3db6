# Explicit FEM×DEM at toy scale (seconds): the smoke homogeneous specimen (1 x 2 mesh, 8 Gauss
# points of 40-disk REVs) with fem.scheme explicit, to 0.4 % (SPEC §7b).
#   femdem fem-biaxial configs/smoke/fem_explicit.yaml --revs results/smoke/selected.h5
# Scale: 8 Gauss points x 40 disks to 0.4 %: about 1e6 particle-steps, seconds.
# It warns "explicit run not quasi-static" (at 0.275 %: kinetic energy 4 % of the platen work,
# threshold 1 %) on purpose: transit_strain 1e-3, five times the paper configs' 2e-4, keeps it to
# seconds for the tests, which check the scheme's mechanics (bits, resume, cost), not its
# answer; the paper configs' numerics do not warn.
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
