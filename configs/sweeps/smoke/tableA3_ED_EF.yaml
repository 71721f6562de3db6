# Smoke version of Table A.3 (E_D|E_F): smoke FEM×DEM problem, 0.4 %; reference E_F 0.005 alone.
# Scale: 4 runs of about 1e7 particle-steps (seconds each).
name: smoke-tableA3
experiment: fem-biaxial
base: ../../smoke/fem_homogeneous.yaml
runs:
  - {name: LPC, set: {fem.ED: 0.01, fem.EF: null}}
  - {name: HPC, set: {fem.ED: 0.01, fem.EF: 0.02}}
  - {name: EF-0.02, set: {fem.ED: null, fem.EF: 0.02}}
reference: {name: EF-0.005, set: {fem.ED: null, fem.EF: 0.005}}
