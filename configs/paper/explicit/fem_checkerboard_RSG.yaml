# Measured: completed to 8 % on 2026-12-18: 34 947 macro steps, 8.79e10 particle-steps (2.09 x the floor), 1 228 s on 2 nearly quiet cores (points dealt); peak q/sigma0 1.815 at 1.45 %, residual 1.001; a band at -54 to -49 deg from the top-left corner from 4 %, 60-65 % of its points in RS-B elements (docs/reproduction.md)
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# Checkerboard RSG specimen (paper Fig. 8-11): strong in the bottom-left element and every second.
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: checkerboard-RSG-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# [strong, weak] = [RS-A, RS-B] by our pure DEM peaks (configs/paper/dem_biaxial.yaml); the paper's
# pairs may rank the other way (its weak: PF-B, CN-A, RS-A).
pattern: {kind: checkerboard, labels: [RS-A, RS-B]}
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
