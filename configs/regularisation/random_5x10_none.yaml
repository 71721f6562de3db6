# Measured: see docs/regularisation.md, "FEM×DEM".
# Scale: 200 Gauss points of 100-disk REVs to 4 %: measured 1.09e10 particle-steps (2.03 x the floor), 21 102 macro steps, 174 s on 2 cores.
# Random CNG of the regularisation study (issue 28, claim 4): half the elements CN-A (the weak
# REV of these 100-disk REVs: pure DEM peak 1.788 against CN-B's 1.970 at IN 1e-4), drawn with
# the paper config's seed; the shipped explicit numerics
# (configs/paper/explicit/fem_random_CNG.yaml) but for the platens, to 4 %.
name: sg-random-CNG-5x10-none
revs: results/regularisation/selected.h5
pattern: {kind: random, labels: [CN-B, CN-A], weak_fraction: 0.5, seed: 2016}
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.04, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}
fem:
  scheme: explicit
  # both platens moving, damping against their affine field: with the top platen alone the
  # unregularised 5 x 10 specimen formed a cap under it (band fit 10 deg at 4 %), as in
  # docs/explicit.md; these options are the softening study's (docs/regularisation.md)
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0, platen_motion: both,
             damping_frame: affine}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
