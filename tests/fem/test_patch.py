"""Patch test: a homogeneous finite deformation imposed on the boundary of a distorted,
curved-edged mesh is reproduced exactly inside (Newton with the neo-Hookean law)."""


import numpy as np
import pytest

from femdem_cli.fem.assembly import Assembler
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import NewtonOptions, TangentPolicy, solve_step

from .conftest import PrescribedBC, distorted


def boundary_dofs(m):
    nodes = np.unique(np.concatenate([m.bottom, m.top, m.left, m.right]))
    fixed = np.zeros(m.n_dofs, bool)
    fixed[2 * nodes] = fixed[2 * nodes + 1] = True
    return nodes, fixed


@pytest.mark.parametrize("law,F", [
    (NeoHookean(100.0, 0.3), np.array([[1.12, 0.15], [-0.07, 0.88]])),      # large strain + rotation
    (LinearElastic(100.0, 0.3), np.array([[1.002, 0.001], [0.0005, 0.997]])),
])
def test_patch_homogeneous_deformation_exact(law, F):
    m = distorted(rectangle_mesh(1.0, 2.0, 3, 4), 0.35, seed=7)
    _, fixed = boundary_dofs(m)
    u_exact = m.nodes @ (F - np.eye(2)).T                       # (nn, 2)
    bc = PrescribedBC(fixed, np.where(fixed, u_exact.ravel(), 0.0))
    asm = Assembler(m, fixed, pressure=0.0)
    state = law.initial_state(np.zeros(m.n_gauss), 0.5)        # prestressed, self-equilibrated
    res = solve_step(asm, bc, law, state, asm.geometry(m.nodes), 1.0, TangentPolicy("exact"), 0,
                     NewtonOptions(ED=1e-13, EF=1e-13, max_iterations=20))
    assert res.converged, res.cause
    # interior nodes: exact to round-off (1e-12 of the displacement scale)
    scale = np.abs(u_exact).max()
    assert np.abs(res.du - u_exact).max() < 1e-11 * scale
    # every Gauss point sees h = F − I and the same stress
    assert np.abs(res.h - (F - np.eye(2))).max() < 1e-11
    s = res.trial.stress
    assert np.abs(s - s[0]).max() < 1e-10 * np.abs(s).max()
