"""Q8 element, quadrature and mesh: the properties the formulation relies on."""

import numpy as np
import pytest

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.assembly import step_geometry
from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh
from femdem_cli.fem.quadrature import gauss_square

from .conftest import distorted


def test_kronecker_and_partition_of_unity(rng):
    assert np.allclose(q8.shape(q8.REF_NODES), np.eye(8), atol=1e-15)
    xi = rng.uniform(-1, 1, (50, 2))
    assert np.allclose(q8.shape(xi).sum(axis=1), 1.0, atol=1e-14)
    assert np.allclose(q8.shape_grad(xi).sum(axis=1), 0.0, atol=1e-14)


def test_serendipity_space_reproduces_complete_quadratics(rng):
    # the 8-node space holds 1, ξ, η, ξ², ξη, η², ξ²η, ξη²: interpolation of these is exact
    xi = rng.uniform(-1, 1, (40, 2))
    for f in (lambda s, t: s * s, lambda s, t: s * t, lambda s, t: t * t,
              lambda s, t: s * s * t, lambda s, t: s * t * t, lambda s, t: 1 + 2 * s - t):
        nodal = f(q8.REF_NODES[:, 0], q8.REF_NODES[:, 1])
        assert np.allclose(q8.shape(xi) @ nodal, f(xi[:, 0], xi[:, 1]), atol=1e-14)


def test_gradients_match_finite_differences(rng):
    xi, e = rng.uniform(-0.9, 0.9, (20, 2)), 1e-6
    fd = np.stack([(q8.shape(xi + [e, 0]) - q8.shape(xi - [e, 0])) / (2 * e),
                   (q8.shape(xi + [0, e]) - q8.shape(xi - [0, e])) / (2 * e)], axis=-1)
    # central difference error O(e²·N''') ~ 1e-12, round-off ~ 1e-10
    assert np.abs(q8.shape_grad(xi) - fd).max() < 1e-9


def test_default_mesh_counts_and_sets():
    m = rectangle_mesh()
    assert (m.n_nodes, m.n_dofs, m.n_elements, m.n_gauss) == (181, 362, 50, 200)
    assert len(m.bottom) == len(m.top) == 11 and len(m.left) == len(m.right) == 21
    assert np.allclose(m.nodes[m.bottom_centre], [0.5, 0.0])
    assert np.allclose(m.nodes[m.top, 1], 2.0) and np.all(np.diff(m.nodes[m.top, 0]) > 0)
    # every node is used, no element centre exists
    assert np.array_equal(np.unique(m.elements), np.arange(m.n_nodes))


def test_lateral_edges_are_counter_clockwise():
    m = rectangle_mesh(nx=3, ny=4)
    x = m.nodes[m.lateral_edges]                         # (8, 3, 2)
    right = x[:, 0, 0] == 1.0
    assert right.sum() == 4 and np.all(x[right][:, 2, 1] > x[right][:, 0, 1])       # upward
    assert np.all(x[~right][:, 2, 1] < x[~right][:, 0, 1])                          # downward
    assert np.allclose(x[:, 1], 0.5 * (x[:, 0] + x[:, 2]))                          # mid-side node


def test_gauss_points_and_volume():
    m = rectangle_mesh(1.0, 2.0, 5, 10)
    gp = gauss_point_coordinates(m)
    assert gp.shape == (200, 2)
    a = 1 / np.sqrt(3)
    # first element [0, 0.2] x [0, 0.2]: GP k nearest corner k
    assert np.allclose(gp[:4], 0.1 + 0.1 * np.array([[-a, -a], [a, -a], [a, a], [-a, a]]))
    geo = step_geometry(m.nodes, m.elements)
    assert geo.dv_n.sum() == pytest.approx(2.0, rel=1e-14)


def test_area_is_exact_on_curved_distorted_mesh():
    # det J of a serendipity quad has degree <= 3 per variable: 2 x 2 Gauss integrates it exactly.
    # Reference: the same area by 6-point Gauss, which is exact to degree 11.
    m = distorted(rectangle_mesh(1.0, 2.0, 3, 4), 0.4, seed=3)
    geo = step_geometry(m.nodes, m.elements)
    p, w = np.polynomial.legendre.leggauss(6)
    pts = np.array([[s, t] for s in p for t in p])
    wts = np.array([a * b for a in w for b in w])
    jac = np.einsum("eai,gaj->egij", m.nodes[m.elements], q8.shape_grad(pts))
    exact = (np.linalg.det(jac) * wts).sum()
    assert geo.dv_n.sum() == pytest.approx(exact, rel=1e-13)
    assert exact == pytest.approx(2.0, rel=1e-13)       # the outer boundary is unchanged


def test_quadrature_weights():
    p, w = gauss_square(2)
    assert w.sum() == pytest.approx(4.0) and np.allclose(np.abs(p), 1 / np.sqrt(3))
