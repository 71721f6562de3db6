# The paper's conclusion asks for a finer mesh: IMP on 10 x 20 Q8 (800 Gauss points), the weak
# region the same piece of the specimen as on 5 x 10 (element [1, 3] there = the 2 x 2 block of
# elements ix 2-3, iy 6-7 here), so only the mesh changes.
# Scale: 800 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (1.7e11 particle-
# steps at the floor, 2.2-2.4x that once the specimen localises, as on 5 x 10): about 4 x the
# 5 x 10 run, 2-4 h on 2 cores.
# Measured: interrupted by us at 3.35 % on 2026-12-22: 27 373 macro steps, 1.87e11 particle-steps, 6 576 s
# on 2 cores, quiet; peak q/sigma0 1.686 at 1.30 %; band -48 deg at 2 % (1.0 element), a wedge under the top
# platen, never in the weak block (docs/reproduction.md, claim 9). To 8 %: about 5 h more by its last rows' pace.
name: imperfection-IMP-explicit-10x20
revs: results/paper/selected.h5
pattern:
  kind: map
  rows:   # top row first, 20 rows of 10
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
mesh: {width: 1.0, height: 2.0, nx: 10, ny: 20}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.08, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}   # no relaxation: LE and min_iterations do not apply
fem:
  scheme: explicit   # SPEC §7b: central differences, each REV strained once along its path
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
