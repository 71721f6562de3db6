"""The nested-dissection order of the second-gradient block system (fem/ordering.py): a
permutation whose separators separate, that fills less than SuperLU's own ordering, and a
block solve in it that is the condensed system's solution."""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.ordering import element_graph, nested_dissection
from femdem_cli.fem.second_gradient import SecondGradient


def grid(nx, ny):
    """The 5-point graph of an nx × ny grid of points and their coordinates."""
    i = np.arange(nx * ny).reshape(ny, nx)
    e = [(i[:, :-1], i[:, 1:]), (i[:-1, :], i[1:, :])]
    r = np.concatenate([a.ravel() for a, _ in e])
    c = np.concatenate([b.ravel() for _, b in e])
    g = sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(nx * ny,) * 2)
    xy = np.column_stack([(i % nx).ravel(), (i // nx).ravel()]).astype(float)
    return (g + g.T).tocsr(), xy


def test_the_order_is_a_permutation_whose_separators_are_grid_lines():
    g, xy = grid(17, 33)
    p = nested_dissection(g, xy, leaf=8)
    assert np.array_equal(np.sort(p), np.arange(g.shape[0]))
    # the last unknowns are the first separator: one grid line across the longer extent
    # (33 points high: a row of 17 at mid-height)
    last = p[-17:]
    assert len(np.unique(xy[last, 1])) == 1 and abs(xy[last[0], 1] - 16) <= 1
    # the fill of a dissection: on a 65 × 129 grid, L holds under half the entries that the
    # row-by-row order (a band of width 65) gives it (measured 0.38; COLAMD's 1.19 × ours)
    g, xy = grid(65, 129)
    a = (g + 4.0 * sp.eye(g.shape[0])).tocsc()
    p = nested_dissection(g, xy)
    kw = {"permc_spec": "NATURAL", "diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
    assert spla.splu(a[p][:, p].tocsc(), **kw).L.nnz < 0.5 * spla.splu(a, **kw).L.nnz


def test_the_element_graph_links_the_unknowns_of_each_element_and_no_others():
    dofs = np.array([[0, 1, -1], [1, 2, 3]])
    a = element_graph(dofs, 5).toarray() > 0
    want = np.zeros((5, 5), bool)
    for row in dofs:
        k = row[row >= 0]
        want[np.ix_(k, k)] = True
    assert np.array_equal(a, want)


def test_the_block_solve_is_the_condensed_solution_and_fills_less_than_colamd():
    mesh = rectangle_mesh(1.0, 2.0, 8, 16)
    sg = SecondGradient(mesh, D=0.06, r=1000.0)
    free = np.arange(1, mesh.n_dofs)          # one dof held: the rest floats but for K
    rng = np.random.default_rng(3)
    # a symmetric stand-in for K_ff with the mesh's element pattern, indefinite like a
    # softening one (a few negative directions)
    g = element_graph(np.stack([(2 * e[:, None] + np.arange(2)).ravel() for e in mesh.elements]),
                      mesh.n_dofs)[free][:, free]
    k = sp.csr_matrix(g.multiply(rng.uniform(-1, 1, g.shape)))
    k = 0.5 * (k + k.T) + 30.0 * sp.eye(len(free))
    rhs = rng.standard_normal(len(free))
    x = sg.block_solve(k, free, rhs)
    # the condensed system: (K + K_sg,ff) x = rhs, K_sg applied matrix-free
    full = np.zeros(mesh.n_dofs)
    full[free] = x
    res = k @ x + sg.condensed_matvec(full)[free] - rhs
    assert np.abs(res).max() < 1e-9 * np.abs(rhs).max()
    m = sg.block_matrix(k, free).tocsc()
    p = sg.block_ordering(free)
    nd = spla.splu(m[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.01,
                   options={"SymmetricMode": True})
    colamd = spla.splu(m)
    # measured 0.58 here (0.32 on 40 × 80, where the dissection's advantage grows)
    assert nd.L.nnz + nd.U.nnz < 0.8 * (colamd.L.nnz + colamd.U.nnz)
