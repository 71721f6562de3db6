"""FE cost benchmark (SPEC §13): one Newton iteration on the 5 × 10 Q8 mesh.

One iteration = iterate kinematics + residual + element matrices + sparse K_ff + splu
factorisation and solve — everything the FE does per iterate besides the material. Timed on a
pre-deformed neo-Hookean specimen (non-trivial stress and geometry); the material's own
evaluation and tangent are reported apart (for DEM they are the REV runs).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import StepController, TangentPolicy


def bench_fe(repeats: int = 5, iterations: int = 20) -> dict:
    """Median over ``repeats`` of the mean time of ``iterations`` FE iterations (ms)."""
    mesh = rectangle_mesh(1.0, 2.0, 5, 10)
    sim = BiaxialSimulation(mesh, np.full(mesh.n_elements, "A", dtype=object), NeoHookean(400.0, 0.3),
                            1.0, "smooth", TangentPolicy("exact"),
                            controller=StepController(1e-2, 5e-5, 1e-2))
    sim.run(0.02)                                       # 1 % axial strain: a deformed state
    asm, ne = sim.asm, mesh.n_elements
    geo = asm.geometry(sim.x)
    du = sim.bc.increment(1e-3).reshape(-1, 2)
    du[:, 0] += 1e-4 * mesh.nodes[:, 0]                  # a non-trivial iterate
    kin = asm.kinematics(geo, du)
    h = kin.h.reshape(-1, 2, 2)

    def material():
        trial = sim.law.evaluate(sim.committed, h)
        return trial, sim.law.tangent(sim.committed, trial)

    trial, c = material()
    sig, c4 = trial.stress.reshape(ne, 4, 2, 2), c.reshape(ne, 4, 4, 4)

    def fe_iteration():
        k = asm.kinematics(geo, du)
        r = asm.residual(geo, k, sig, du)
        ke = asm.element_matrices(k, sig, c4)
        return spla.splu(asm.free_matrix(ke)).solve(-r[asm.free])

    def assembly_only():
        k = asm.kinematics(geo, du)
        asm.residual(geo, k, sig, du)
        return asm.free_matrix(asm.element_matrices(k, sig, c4))

    kff = assembly_only()

    def timed(fn):
        fn()
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(iterations):
                fn()
            out.append((time.perf_counter() - t0) / iterations * 1e3)
        return float(np.median(out))

    return {
        "fe_iteration_ms": timed(fe_iteration),
        "fe_assembly_ms": timed(assembly_only),
        "fe_solve_ms": timed(lambda: spla.splu(kff).solve(np.ones(kff.shape[0]))),
        "fe_material_ms": timed(material),
        "fe_mesh": "5x10 Q8, 2x2 Gauss",
        "fe_dofs": mesh.n_dofs,
        "fe_free_dofs": int(asm.nf),
        "fe_gauss_points": mesh.n_gauss,
        "fe_nnz": int(kff.nnz),
    }
