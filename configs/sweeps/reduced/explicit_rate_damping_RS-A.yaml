# REDUCED: the explicit scheme's macro rate x local damping on homogeneous RS-A (1 x 2 mesh of
# 400-disk REVs, paper REVs, IN 1e-4) to 2 %, past the peak, plus a time step above the
# stability bound. The failure map shows where the answer stops being quasi-static ('finished,
# wrong') and where the step is unstable. Reference: the slowest rate.
# Scale: 8 runs of about 5e8-1e9 particle-steps (a minute or two each on 2 cores).
name: explicit-rate-damping-RS-A-reduced
experiment: fem-biaxial
base: ../../paper/explicit/fem_homogeneous_RS-A.yaml
set: {mesh.nx: 1, mesh.ny: 2, loading.max_axial_strain: 0.02, fem.explicit.row_every: 2.5e-4}
grid: {fem.explicit.transit_strain: [2.0e-3, 5.0e-4, 2.0e-4], fem.explicit.damping: [0.0, 0.7]}
runs:
  - {name: unstable-dt, set: {fem.explicit.safety: 1.6}}
reference: {name: slow, set: {fem.explicit.transit_strain: 5.0e-5}}
