# The paper's conclusion asks for a finer mesh: random CNG on 10 x 20 Q8 (800 Gauss points),
# half of the 200 elements weak (CN-A), drawn with seed 2016 (another draw than on 5 x 10: a
# finer random field of the same two REVs).
# Scale: 800 Gauss points x about one pure DEM test of a 400-disk REV to 8 % (1.7e11 particle-
# steps at the floor, 2.2-2.4x that once the specimen localises): about 4 x the 5 x 10 run,
# 2-4 h on 2 cores. Not run yet.
name: random-CNG-explicit-10x20
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
pattern: {kind: random, labels: [CN-B, CN-A], weak_fraction: 0.5, seed: 2016}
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
