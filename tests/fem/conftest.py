"""Shared builders for the FE tests (no DEM anywhere)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from femdem_cli.fem.material import AnalyticLaw
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.mesh import RectangleMesh


@dataclass
class PrescribedBC:
    """Boundary conditions that prescribe ``values`` (ndof,) on the ``fixed`` dofs (ndof,)
    bool, scaled by the step's load increment (the Newton loop's BC protocol)."""
    fixed: np.ndarray
    values: np.ndarray

    def increment(self, delta):
        return delta * self.values


def distorted(mesh: RectangleMesh, amount: float, seed: int = 0) -> RectangleMesh:
    """Move every interior node (corners and mid-sides: curved edges) by up to ``amount`` of
    the element size; boundary nodes stay on the straight boundary."""
    rng = np.random.default_rng(seed)
    x = mesh.nodes.copy()
    dx, dy = mesh.width / mesh.nx, mesh.height / mesh.ny
    on_boundary = np.zeros(mesh.n_nodes, dtype=bool)
    on_boundary[np.concatenate([mesh.bottom, mesh.top, mesh.left, mesh.right])] = True
    inner = ~on_boundary
    x[inner] += amount * rng.uniform(-0.5, 0.5, (inner.sum(), 2)) * [dx, dy]
    return replace(mesh, nodes=x)


class ConstantStress(AnalyticLaw):
    """A 'law' whose stress never changes and whose operator is zero: the stiffness of the
    assembled problem is then purely geometric (+ follower)."""
    name = "constant_stress"

    def __init__(self, stress: np.ndarray):
        self.stress = np.asarray(stress, float)

    def initial_state(self, labels, sigma0):
        return {"stress": np.broadcast_to(self.stress, (len(labels), 2, 2)).copy()}

    def _evaluate(self, state, h):
        return state["stress"].copy(), {"stress": state["stress"].copy()}, np.zeros(len(h), bool)

    def _tangent(self, state, h):
        return np.zeros((len(h), 4, 4))


class BreakingElastic(LinearElastic):
    """Linear elastic until the cumulative axial compression −Σh_yy exceeds ``limit`` at a
    point; that point then reports failure (like an REV that became unstable)."""

    def __init__(self, E, nu, limit):
        super().__init__(E, nu)
        self.limit = limit
        self.name = "breaking_elastic"

    def initial_state(self, labels, sigma0):
        st = super().initial_state(labels, sigma0)
        st["eyy"] = np.zeros(len(labels))
        return st

    def evaluate(self, state, h):
        trial = super().evaluate(state, h)
        eyy = state["eyy"] - h[:, 1, 1]
        trial.state["eyy"] = eyy
        trial.failed = eyy > self.limit
        return trial


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


TIMING = ("wall_time", "material_time", "fe_time", "io_time")


def same_results(a, b) -> list[str]:
    """Names of the datasets that differ between two FemResults (timing columns skipped)."""
    bad = [k for k in a.steps if k not in TIMING
           and not np.array_equal(a.steps[k], b.steps[k], equal_nan=True)]
    return bad + [k for k in a.fields
                  if not np.array_equal(a.fields[k], b.fields[k], equal_nan=True)]
