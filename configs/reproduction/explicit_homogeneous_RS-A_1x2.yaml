# REPRODUCTION run (docs/reproduction.md, issue "explicit scheme"): homogeneous RS-A with the
# explicit scheme on a 1 x 2 mesh to 8 %, against the pure DEM test of the same REV and the
# implicit run configs/reproduction/fem_homogeneous_RS-A_1x2.yaml.
# Scale: 8 Gauss points x one pure DEM test of a 400-disk REV (~1.7e9 particle-steps).
name: repro-explicit-homogeneous-RS-A-1x2
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
pattern: {kind: homogeneous, labels: [RS-A]}
mesh: {width: 1.0, height: 2.0, nx: 1, ny: 2}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.08, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}
fem:
  scheme: explicit
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 2.5e-4, kinetic_limit: 1.0}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
