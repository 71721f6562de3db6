# Measured: completed to 8 % on 2026-12-18: 38 880 macro steps, 9.69e10 particle-steps (2.31 x the floor), 1 363 s on 2 nearly quiet cores (points dealt); peak q/sigma0 1.657 at 0.75 %, residual 0.959; the band rises to the right (+46 to +50 deg) through the PF-A elements, as in random CNG and RSG with the same layout (docs/reproduction.md)
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# Random PFG specimen (paper Fig. 8-11): half of the 50 elements weak, drawn with seed 2016.
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: random-PFG-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# [strong, weak] = [PF-B, PF-A] by our pure DEM peaks (configs/paper/dem_biaxial.yaml); the paper's
# pairs may rank the other way (its weak: PF-B, CN-A, RS-A).
pattern: {kind: random, labels: [PF-B, PF-A], weak_fraction: 0.5, seed: 2016}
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
