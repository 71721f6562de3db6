# Explicit scheme: macro loading rate (fem.explicit.transit_strain) x local damping on the smoke
# specimen (1 x 2 mesh, 40-disk REVs, 0.4 %), and a time step above the stability bound: the
# failure map shows where the answer stops being quasi-static and where the step is unstable.
# Reference: the slowest rate. Scale: 8 runs of about 1e6 particle-steps (seconds each).
name: smoke-explicit-rate-damping
experiment: fem-biaxial
base: ../../smoke/fem_explicit.yaml
grid: {fem.explicit.transit_strain: [3.0e-3, 1.0e-3, 3.0e-4], fem.explicit.damping: [0.0, 0.7]}
runs:
  - {name: unstable-dt, set: {fem.explicit.safety: 1.6, fem.explicit.transit_strain: 1.0e-3}}
reference: {name: slow, set: {fem.explicit.transit_strain: 1.0e-4, fem.explicit.damping: 0.7}}
