# Measured (both platens, damping against their affine field: this config's loading since 2026-12-25): completed to 8 % on 2026-12-25: 42 846 macro steps, 8.19e10 particle-steps (2.05 x the floor), 3 606 s on one core beside two or three other runs; peak q/sigma0 1.633 at 1.75 %, residual 1.065; 75-95 % of the top decile of strain in the weak elements from 1 % to 2 %, a band from 3 % (-48 to -45 deg, one element; 70 % weak at 3 %, 55 % at 6-8 %) (docs/explicit.md, "Paper scale")
# Measured with the top platen alone (the loading before 2026-12-25): completed to 8 % on 2026-12-18 (one row above the out-of-balance threshold, at 7 %): 34 851 macro steps, 9.49e10 particle-steps (2.26 x the floor), 1 762 s on 2 cores (points dealt to the workers); peak q/sigma0 1.689 at 1.70 %, residual 0.921; the band rises to the right (+35 to +45 deg) through the CN-A elements (docs/reproduction.md)
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# Random CNG specimen (paper Fig. 8-11): half of the 50 elements weak, drawn with seed 2016.
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: random-CNG-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# [strong, weak] = [CN-B, CN-A] by our pure DEM peaks (configs/paper/dem_biaxial.yaml); the paper's
# pairs may rank the other way (its weak: PF-B, CN-A, RS-A).
pattern: {kind: random, labels: [CN-B, CN-A], weak_fraction: 0.5, seed: 2016}
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.08, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}   # no relaxation: LE and min_iterations do not apply
fem:
  scheme: explicit   # SPEC §7b: central differences, each REV strained once along its path
  # both platens toward each other, the damping against their affine field: the loading under
  # which the band's start obeys the REVs, not the moving platen (docs/explicit.md, "Paper
  # scale"); `--set fem.explicit.platen_motion=top --set fem.explicit.damping_frame=absolute`
  # gives the loading of before 2026-12-25
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0, platen_motion: both,
             damping_frame: affine}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
