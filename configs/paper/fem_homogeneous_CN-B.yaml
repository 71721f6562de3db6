# Measured with --set dem.min_iterations=0, 2026-12-22, quiet 2-core machine: 25 min reached 0.656 % (13 load steps, 48 Newton iterations, 6 cuts, 5.35e10 particle-steps; docs/reproduction.md, "The implicit scheme at 5 x 10")
# Homogeneous FEM×DEM biaxial test, every element CN-B (paper Fig. 6-7).
# Paper Table A.4: IN 1e-4, LE 2, PM 15e-6, to 8 % axial strain (ED|EF: see fem); 5 x 10 Q8 mesh,
# 200 Gauss points of 400-disk REVs. Scale: about 1.2e12 particle-steps (SPEC §13): hours on
# 2 cores (see `femdem bench`, paper_scale_estimate_h); move it to a cluster with the
# executor block (kind: dask, cluster: {kind: slurm, ...}).
name: homogeneous-CN-B
revs: results/paper/selected.h5
ranking: results/paper/dem_biaxial.h5
pattern: {kind: homogeneous, labels: [CN-B]}
mesh: {width: 1.0, height: 2.0, nx: 5, ny: 10}
material: {kind: dem}
loading: {confining_pressure: 1.0, max_axial_strain: 0.08, platens: smooth}
dem: {IN: 1.0e-4, LE: 2, min_iterations: 10000, max_iterations: 200000, f_dt: 0.1, integrator: verlet}
fem: {tangent: {method: perturbation_averaged, PM: 1.5e-5, n_steps: 10},
      # ours, not Table A.4's ED 0.01 | EF NA: at the peak an REV's stress answers the
      # iterate's strain by jumps (slip events) that keep E_D above 0.01 whatever the step
      # (measured: every run stopped there at the minimum step); E_F's floor is 1e-3
      ED: null, EF: 0.005, max_iterations: 25,
      initial_step: 5.0e-4, min_step: 5.0e-5, max_step: 2.0e-3,
      acceleration: aitken}   # ours too: relaxed corrections (fem/newton.py)
executor: {kind: process, workers: 2}
