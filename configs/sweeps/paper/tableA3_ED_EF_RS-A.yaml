# Paper Table A.3 on RS-A: precision E_D|E_F = 0.01|NA (LPC) against 0.01|0.02 (HPC), to 8 %
# axial strain, 5 x 10 mesh of 400-disk REVs; also E_F alone (our addition: E_F is the
# criterion that REV stress noise cannot stall, see docs/reproduction.md).
# Scale: 3 runs of about 1.2e12 particle-steps: hours each on 2 cores.
name: tableA3-RS-A
experiment: fem-biaxial
base: ../../paper/fem_homogeneous_RS-A.yaml
runs:
  - {name: LPC, set: {fem.ED: 0.01, fem.EF: null}}
  - {name: HPC, set: {fem.ED: 0.01, fem.EF: 0.02}}
  - {name: EF-only, set: {fem.ED: null, fem.EF: 0.02}}
reference: HPC
