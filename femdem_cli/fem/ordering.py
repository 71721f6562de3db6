"""Fill-reducing orderings of the unknowns of a mesh's sparse systems.

SuperLU's own column orderings (COLAMD, minimum degree on AᵀA or A + Aᵀ) fill the
second-gradient block system in (u, v) badly: L + U hold 28 × the matrix's entries on 40 × 80
with COLAMD, and its factorisation takes 8 × longer than after a geometric nested dissection
(docs/regularisation.md, "Cost per macro step"). A rectangular mesh has short straight
separators (the unknowns on one element-boundary line), so the dissection is geometric: split
the unknowns at the coordinate near the median across the set's longer extent that leaves the
smallest separator, order both halves recursively, the separator last.

The order depends on the graph and the coordinates only, never on the matrix's values: a
resumed run factorises in the same order, to the same bits.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

LEAF = 16        # unknowns below which a set is not split further (8-32 factor alike)
CANDIDATES = 3   # split coordinates tried either side of the median


def element_graph(dofs: np.ndarray, n: int) -> sp.csr_matrix:
    """Adjacency (n, n) of unknowns that share an element: ``dofs`` (ne, k) lists each
    element's unknowns, −1 for none (a constrained dof)."""
    keep = dofs >= 0
    rows = np.repeat(np.arange(len(dofs)), dofs.shape[1])[keep.ravel()]
    inc = sp.csr_matrix((np.ones(len(rows)), (rows, dofs[keep])), shape=(len(dofs), n))
    return (inc.T @ inc).tocsr()


def _split(sub: sp.csr_matrix, c: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(left, separator) masks of the best split of one set at a value of coordinate c (m,):
    left = c ≤ value, separator = the left unknowns with a neighbour on the right."""
    vals = np.unique(c)
    if len(vals) < 2:
        return None
    k = int(np.searchsorted(vals, np.median(c)))
    best = None
    for j in range(max(0, k - CANDIDATES), min(len(vals) - 1, k + CANDIDATES)):
        left = c <= vals[j]
        sep = left & ((sub @ (~left).astype(float)) > 0)
        # a smaller separator first; of equal ones, the more balanced halves
        score = (int(sep.sum()), abs(int(left.sum()) - int((~left).sum())))
        if best is None or score < best[0]:
            best = (score, left, sep)
    return None if best is None else best[1:]


def nested_dissection(graph: sp.csr_matrix, xy: np.ndarray, leaf: int = LEAF) -> np.ndarray:
    """A permutation (n,) of the unknowns (new position → old index) that orders each set's
    two halves before their separator.

    graph: (n, n) symmetric adjacency (values ignored); xy: (n, 2) a point of each unknown."""
    graph = sp.csr_matrix(graph)
    out: list[np.ndarray] = []
    stack = [np.arange(graph.shape[0])]
    # depth first, right half before left, separators after both: the list is built in
    # reverse and turned round at the end
    while stack:
        idx = stack.pop()
        if len(idx) <= leaf:
            out.append(idx[::-1])
            continue
        p = xy[idx]
        axis = int(np.argmax(p.max(axis=0) - p.min(axis=0)))
        split = _split(graph[idx][:, idx], p[:, axis])
        if split is None:
            out.append(idx[::-1])
            continue
        left, sep = split
        a, b = idx[left & ~sep], idx[~left]
        if len(a) == 0 or len(b) == 0:
            out.append(idx[::-1])
            continue
        out.append(idx[sep][::-1])
        stack.append(a)
        stack.append(b)
    return np.concatenate(out)[::-1]
