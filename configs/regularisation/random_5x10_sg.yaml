# Measured: see docs/regularisation.md, "FEM×DEM".
# Random CNG of the regularisation study (issue 28, claim 4): half the elements CN-A (the weak
# REV of these 100-disk REVs: pure DEM peak 1.788 against CN-B's 1.970 at IN 1e-4), drawn with
# the paper config's seed; the shipped explicit numerics
# (configs/paper/explicit/fem_random_CNG.yaml) to 4 %.
# Regularised: D 0.3 sets a band FWHM pi sqrt(D/|H|) of about 0.34 (3.4 elements of 10 x 20)
# for the softening |H| ~ 26 sigma0 these REVs show in shear past their peak (their pure DEM
# tests: tau = q/2 falls 0.095 while gamma grows 0.0036); r 1000 is 38 |H|, and against the
# advice's bound for REVs (|H| <= 700/20 sigma0) it narrows a band by under 2 % (warned).
name: sg-random-CNG-5x10-D0.3
revs: results/regularisation/selected.h5
pattern: {kind: random, labels: [CN-B, CN-A], weak_fraction: 0.5, seed: 2016}
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.04, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}
fem:
  scheme: explicit
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0}
  checkpoint_every: 60
  regularisation: {kind: second_gradient, D: 0.3, r: 1000.0}
executor: {kind: process, workers: 2}
