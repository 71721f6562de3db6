# REPRODUCTION run (docs/explicit.md, issue 30): configs/reproduction/fem_imperfection_3x6.yaml
# (the implicit 3 x 6 IMP, whose band started in the weak element to 1.05 %) with the explicit
# scheme's shipped numerics (configs/paper/explicit/), to 2 %: where the explicit band starts on
# the same specimen. `--set fem.explicit.platen_motion=both --set
# fem.explicit.damping_frame=affine` gives the symmetric loading.
# Scale: 72 Gauss points x one pure DEM test of a 400-disk REV to 2 %, and the localised run's
# excess: measured in docs/explicit.md.
name: repro-imperfection-IMP-3x6-explicit
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
# the weak element: left column, third row from the bottom (as fem_imperfection_3x6.yaml)
pattern: {kind: imperfection, labels: [CN-B, CN-A], element: [0, 2]}
mesh: {width: 1.0, height: 2.0, nx: 3, ny: 6}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.02, platens: smooth}
dem: {IN: 1.0e-4, f_dt: 0.1, integrator: verlet}
fem:
  scheme: explicit
  explicit: {transit_strain: 2.0e-4, ramp_transits: 10, damping: 0.7, safety: 0.5,
             row_every: 5.0e-4, kinetic_limit: 1.0}
  checkpoint_every: 60
executor: {kind: process, workers: 2}
