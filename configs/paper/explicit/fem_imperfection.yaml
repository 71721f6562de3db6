# Measured (both platens, damping against their affine field: this config's loading since 2026-12-25): completed to 8 % on 2026-12-25: 42 734 macro steps, 7.94e10 particle-steps (1.98 x the floor), 2 012 s on one core beside another run; peak q/sigma0 1.669 at 2.85 %, residual 1.022; the onset in the weak element (the most strained of 50 at 1 %), then a band at -45 to -48 deg through the centre from 4 % that misses it (36th-37th) (docs/explicit.md, "Paper scale")
# Measured with the top platen alone (the loading before 2026-12-25): completed to 8 % on 2026-12-18: 37 475 macro steps, 9.56e10 particle-steps (2.27 x the floor), 3 290 s on 2 cores shared with tests (load 3-5); peak q/sigma0 1.673 at 1.50 %, residual 0.964; the band starts at the top-left corner and never enters the weak element (docs/reproduction.md)
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# IMP (paper section 7, Fig. 12, Table VI): one CN-A element in a CN-B specimen.
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: imperfection-IMP-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# The paper does not give the element's position in text; ours is the second column, fourth row
# from the bottom (left of the centre line, below mid-height), so a band through it can reach a side.
pattern: {kind: imperfection, labels: [CN-B, CN-A], element: [1, 3]}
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
