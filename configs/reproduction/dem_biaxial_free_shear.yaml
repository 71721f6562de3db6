# The pure DEM test of the six selected REVs with the cell's shear free (sigma_xy servoed to 0):
# the state a homogeneous FE specimen between smooth platens gives its Gauss points, hence the
# like-for-like reference of a homogeneous FEM x DEM run (docs/reproduction.md, "explicit
# against the DEM test"). Otherwise configs/paper/dem_biaxial.yaml.
# Scale: 6 tests of 400 disks to 8 %; measured 3.4 min on 2 cores shared with a paper-scale run.
revs: results/paper/selected.h5
labels: [PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]
IN: 1.0e-4
max_axial_strain: 0.08
sample_every: 1.0e-4
lateral: constant_stress
shear: free
dem: {LE: 2, f_dt: 0.1, integrator: verlet}
executor: {kind: process, workers: 2}
