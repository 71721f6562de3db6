# Measured: see docs/regularisation.md, "FEM×DEM".
# Scale: 3 200 Gauss points of 100-disk REVs to 4 %: not run to the end here. Measured: to 1.3 %
# in 52 min on one core (two runs at once, 3 100 s; 0.09-0.15 s a macro step, 30 us a Gauss
# point's REV call, as on 10 x 20), then to 2.05 % in 29 more min (resumed, one core beside other
# runs), stopped and resumable; twice 10 x 20's macro steps to 4 % (61 k) projects 1.6 h on 2
# quiet cores: a cluster run, --resume-able.
# IMP of the regularisation study (issue 28): one CN-A element (the weak REV of these 100-disk
# REVs: pure DEM peak 1.788 against CN-B's 1.970 at IN 1e-4) in a CN-B specimen, at the same
# physical place on every mesh (x 0.2-0.4, y 0.6-0.8: element (1, 3) of 5 x 10), the shipped
# explicit numerics (configs/paper/explicit/fem_imperfection.yaml) but for the platens, to 4 %.
# Regularised: D 0.06 gives a band FWHM pi sqrt(D/|H|) of 0.16-0.34 (3.2-6.8 elements of
# 20 x 40) for |H| 24-5 sigma0: the shear tangent tau = q/2 over gamma = eps_1 - eps_3 of the
# weak REV's pure DEM test is 24 in its first post-peak drop (0.86-1.0 %) and 4.7 from peak to
# residual on average (CN-B 10.9): these REVs have no single softening modulus, so the run
# measures the width D gives. D 0.3 left the 5 x 10 specimen without a band (docs/
# regularisation.md). r 1000 is 40-200 |H|; against the advice's bound for REVs
# (|H| <= 700/20 sigma0) it narrows a band by under 2 % (warned).
name: sg-imp-20x40-D0.06
revs: results/regularisation/selected.h5
pattern:
  kind: map
  rows:   # top row first
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-A, CN-A, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-A, CN-A, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-A, CN-A, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-A, CN-A, CN-A, CN-A, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
    - [CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B, CN-B]
mesh: {width: 1.0, height: 2.0, nx: 20, ny: 40}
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
  regularisation: {kind: second_gradient, D: 0.06, r: 1000.0}
executor: {kind: process, workers: 2}
