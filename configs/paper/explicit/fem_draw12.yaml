# The paper's "more REVs" (its conclusion): each of the 50 elements takes one of 12 REVs of the 24
# generated (configs/paper/revs.yaml), balanced (2 REVs on 5 elements, 10 on 4) and placed by seed
# 2016 (fem/patterns.py, kind draw); against the two-REV random CNG run (fem_random_CNG.yaml).
# The 12 are the first twelve generated, 000-011, chosen blind to their properties; they include
# CN-B (000) and CN-A (008) of Table III.
# Scale: 200 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (4e10 particle-
# steps at the floor, 2.2-2.4x that once the specimen localises).
# Measured: completed to 8 % on 2026-12-23: 37 060 macro steps, 9.73e10 particle-steps (2.3 x the
# floor), 4 238 s on 2 cores (points dealt; on a machine about 2.4 x slower per particle-step than the
# one of 2026-12-18, where random CNG took 1 762 s for 9.49e10); peak q/sigma0 1.566 at 1.00 %,
# residual 0.939; one band from the top-left corner falling at -55 to -47 deg, starting in the
# weakest REV (005) (docs/reproduction.md, claim 9)
name: draw12-explicit
revs: results/paper/revs.h5
pattern: {kind: draw, labels: ["000", "001", "002", "003", "004", "005", "006", "007", "008", "009", "010", "011"], seed: 2016}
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
