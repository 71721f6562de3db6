# Measured: completed to 8 % on 2026-12-18: 36 936 macro steps, 9.71e10 particle-steps (2.31 x the floor), 1 350 s on 2 nearly quiet cores (points dealt); peak q/sigma0 1.943 at 0.75 %, residual 0.919; the strain gathers under the platen, a band at +10 deg through the top two rows (docs/reproduction.md)
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# Homogeneous FEM×DEM biaxial test, every element PF-B (paper Fig. 6-7).
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: homogeneous-PF-B-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
pattern: {kind: homogeneous, labels: [PF-B]}
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.08, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}   # no relaxation: LE and min_iterations do not apply
fem:
  scheme: explicit   # SPEC §7b: central differences, each REV strained once along its path
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
