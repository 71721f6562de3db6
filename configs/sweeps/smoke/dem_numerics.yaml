# Smoke DEM-level sweep (seconds): integrator x f_dt on the smoke biaxial test of PF-A, with an
# f_dt far beyond the stability limit so the failure map has a failure to show.
# Scale: 40-disk REVs, 1 % axial strain; about 1e7 particle-steps per run.
name: smoke-dem-numerics
experiment: dem-biaxial
base: ../../smoke/dem_biaxial.yaml
label: PF-A
set: {dem.allow_unstable: true}
grid:
  dem.integrator: [verlet, gear3]
  dem.f_dt: [0.05, 0.2, 1.5]
reference: {name: reference, set: {dem.f_dt: 0.02, dem.integrator: verlet}}
