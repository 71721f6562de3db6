# REDUCED (what docs/reproduction.md ran): to 4 % instead of 8 %.
# DEM-level sweep on the pure DEM biaxial test of RS-A (400 disks, to 8 %): inertial number x
# integrator x time-step factor, f_dt up to beyond each integrator's stability limit (the
# failure map shows where each goes unstable). Reference: IN 2e-5, leapfrog, f_dt 0.05.
# Scale: 20 runs of 1e9-1e10 particle-steps (seconds to minutes each); the reference ~10 min.
# (min_iterations is a FEM×DEM setting of the REV call: see min_iterations_RS-A.yaml.)
name: dem-numerics-RS-A-reduced
experiment: dem-biaxial
base: ../../paper/dem_biaxial.yaml
label: RS-A
set: {dem.allow_unstable: true, max_axial_strain: 0.04}
grid:
  IN: [1.0e-3, 1.0e-4]
  dem.integrator: [verlet, gear3]
  dem.f_dt: [0.05, 0.1, 0.2, 0.35, 0.6]
reference: {name: reference, set: {IN: 2.0e-5, dem.integrator: verlet, dem.f_dt: 0.05}}
