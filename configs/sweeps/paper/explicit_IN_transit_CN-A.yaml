# Measured: 2026-12-22, alone on the quiet 2-core machine: 4 runs in 23.4 min; the reference 479 s, 1.41e10 particle-steps, 8 006 macro steps (docs/reproduction.md, claim 8)
# The explicit scheme's counterparts of Tables A.1 and A.3 on CN-A, at the paper's scale (5 x 10
# Q8 mesh, 200 Gauss points of 400-disk REVs), to 2 % (past the peak) instead of 2 % / 8 %:
# dem.IN is Table A.1's IN (LE does not apply: the explicit REV is loaded continuously, never
# relaxed), and fem.explicit.transit_strain, the macro rate, stands in for Table A.3's E_D|E_F
# (the explicit scheme has no iterations to stop). Reference: the shipped numerics (IN 1e-4,
# transit 2e-4), the finest point, as the paper's reference is the finest of its grid.
# Scale: 4 runs; the reference is a quarter of a paper-scale run (about 6 min on 2 cores), the
# IN 1e-3 runs a tenth of that.
name: explicit-IN-transit-CN-A
experiment: fem-biaxial
base: ../../paper/explicit/fem_homogeneous_CN-A.yaml
set: {loading.max_axial_strain: 0.02, fem.explicit.row_every: 2.5e-4}
grid:
  dem.IN: [1.0e-3, 1.0e-4]
  fem.explicit.transit_strain: [5.0e-4, 2.0e-4]
reference: {name: shipped, set: {dem.IN: 1.0e-4, fem.explicit.transit_strain: 2.0e-4}}
