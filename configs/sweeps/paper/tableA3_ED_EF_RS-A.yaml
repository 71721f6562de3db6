# Paper Table A.3 on RS-A: precision E_D|E_F = 0.01|NA (LPC) against 0.01|0.02 (HPC), to 8 %
# axial strain, 5 x 10 mesh of 400-disk REVs; and E_F alone, the shipped configs' criterion
# (ours: at the peak REV stresses jump with the iterate's strain and hold E_D above 0.01 at any
# step size, while E_F's floor is 1e-3; docs/reproduction.md). Reference: E_F alone at 0.005.
# Scale: 3 runs of about 1.2e12 particle-steps: hours each on 2 cores.
name: tableA3-RS-A
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
runs:
  - {name: LPC, set: {fem.ED: 0.01, fem.EF: null}}
  - {name: HPC, set: {fem.ED: 0.01, fem.EF: 0.02}}
  - {name: EF-0.02, set: {fem.ED: null, fem.EF: 0.02}}
reference: {name: EF-0.005, set: {fem.ED: null, fem.EF: 0.005}}
