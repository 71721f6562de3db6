# Measured: completed to 8 % on 2026-12-18: 33 128 macro steps, 9.32e10 particle-steps (2.22 x the floor), 1 593 s on 2 cores (points dealt, nearly quiet); peak q/sigma0 2.038 at 1.35 %, residual 1.107; one band at -49 deg from 1.4 % (docs/reproduction.md)
# Measured with both platens and the damping against their affine field (`--set fem.explicit.platen_motion=both --set fem.explicit.damping_frame=affine`): completed to 8 % on 2026-12-25: 44 056 macro steps, 9.06e10 particle-steps (2.33 x the floor), 3 953 s on one core beside two or three other runs; peak q/sigma0 2.027 at 1.35 %, residual 1.149; one band at -48 to -47 deg from 1.4 %, one element (docs/explicit.md, "Paper scale")
# The same run with the explicit scheme (fem.scheme: explicit, SPEC §7b): the specimen
# advanced by central differences, each Gauss point's REV strained once along its own
# path at IN 1e-4.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 1.5x that once the specimen localises); minutes on 2 cores (femdem bench:
# explicit_paper_scale_min).
# Homogeneous FEM×DEM biaxial test, every element RS-A (paper Fig. 6-7).
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs.
name: homogeneous-RS-A-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
pattern: {kind: homogeneous, labels: [RS-A]}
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
