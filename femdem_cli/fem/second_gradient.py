"""Local second-gradient regularisation with a penalty-relaxed gradient (``fem.regularisation``).

Mindlin's microstructure restricted to v ≈ ∇u (Chambon, Caillerie & Matsushima 2001; Collin,
Chambon & Charlier 2006), with the constraint enforced by a penalty instead of a multiplier.
The added energy, on the *reference* configuration and small-strain in its second-gradient
part (the macro strains of the biaxial tests are ≤ 8 %; the first-gradient part — the law's
stress, the follower pressure — stays updated-Lagrangian and large-strain)::

    W(u, v) = ∫ ½ D ∇v ⋮ ∇v + ½ r |v − ∇u|² dA

* u: the Q8 displacement; v: the relaxed gradient, 4 components v_ij ≈ ∂u_i/∂X_j (index
  c = 2i + j, the order of the law's h), each a bilinear (Q4) field on the corner nodes.
* The second-gradient law is the one-parameter isotropic linear one: double stress
  τ_ijk = D ∂v_ij/∂X_k. D has units of stress × length², so √(D/|H|) is the material length a
  softening modulus H gives (docs/regularisation.md).
* v is massless: for given u it minimises W, A v = B u with A = D L + r M per component (L, M
  the Q4 Laplacian and mass matrices; natural boundary conditions on v) and (B u)_ij =
  r G_j u_i, G_j = ∫ N_vᵀ ∂_j N_u. The force on u is f = ∂W/∂u = r C u − Bᵀ v (C = ∫ ∇N_uᵀ·∇N_u
  per component). A is constant and the same scalar matrix for all 4 components: it is
  factorised once (SuperLU), and a force costs a few sparse mat-vecs and one pair of
  triangular solves with 4 right-hand sides.
* An affine u gives v = ∇u exactly (a constant is a Q4 field) and W = 0, f = 0: homogeneous
  states are untouched; only strain gradients cost energy.
* The condensed operator K = r C − Bᵀ A⁻¹ B (per displacement component) is symmetric positive
  semi-definite and dense: it is never formed. The implicit scheme solves u and v together
  (:meth:`SecondGradient.block_solve`, in a nested-dissection order); the explicit one takes
  its largest eigenvalue over the lumped mass once (:meth:`SecondGradient.max_eigenvalue`,
  Lanczos with a fixed start, so that it is bitwise the same in a resumed run) for the stable
  time step.

Quadrature: 3 × 3 Gauss, exact for every matrix here on affine (rectangular) elements: C's
integrand ∂N_u ∂N_u is of degree 4 in each variable, G's degree 3, M's 2.

Shapes: nn mesh nodes, nq corner nodes, ne elements, ng = 4 ne mesh Gauss points; u (nn, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.mesh import RectangleMesh
from femdem_cli.fem.ordering import element_graph, nested_dissection
from femdem_cli.fem.quadrature import gauss_square

Q4_REF = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)


def q4_shape(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear shape functions (m, 4) and reference derivatives (m, 4, 2) at xi (m, 2)."""
    xi = np.atleast_2d(xi)
    s, t = xi[:, 0:1], xi[:, 1:2]
    sa, ta = Q4_REF[:, 0], Q4_REF[:, 1]
    n = 0.25 * (1 + s * sa) * (1 + t * ta)
    dn = np.stack([0.25 * sa * (1 + t * ta), 0.25 * ta * (1 + s * sa)], axis=-1)
    return n, dn


@dataclass(frozen=True)
class Operators:
    """The constant sparse matrices of W (reference configuration)."""
    corners: np.ndarray      # (nq,) mesh node of each v node
    el_q: np.ndarray         # (ne, 4) v-node indices per element
    L: sp.csr_matrix         # (nq, nq) ∫ ∇N_v·∇N_v
    M: sp.csr_matrix         # (nq, nq) ∫ N_v N_v
    G: tuple                 # 2 × (nq, nn) ∫ N_vᵀ ∂_j N_u
    C: sp.csr_matrix         # (nn, nn) ∫ ∇N_u·∇N_u


def operators(mesh: RectangleMesh) -> Operators:
    """Assemble L, M, G_0, G_1 and C on the reference mesh."""
    el = mesh.elements
    ne, nn = len(el), mesh.n_nodes
    corners, el_q = np.unique(el[:, :4], return_inverse=True)
    el_q = el_q.reshape(ne, 4)
    pts, wts = gauss_square(3)
    nv, dnv = q4_shape(pts)                                  # (9, 4), (9, 4, 2)
    dnu = q8.shape_grad(pts)                                 # (9, 8, 2)
    jac = np.einsum("eai,gaj->egij", mesh.nodes[el], dnu)    # dX_i/dξ_j (ne, 9, 2, 2)
    inv = np.linalg.inv(jac)
    dv = np.linalg.det(jac) * wts                            # (ne, 9)
    gu = np.einsum("gak,egkj->egaj", dnu, inv)               # (ne, 9, 8, 2)
    gv = np.einsum("gak,egkj->egaj", dnv, inv)               # (ne, 9, 4, 2)
    le = np.einsum("egaj,egbj,eg->eab", gv, gv, dv)
    me = np.einsum("ga,gb,eg->eab", nv, nv, dv)
    ge = [np.einsum("ga,egb,eg->eab", nv, gu[..., j], dv) for j in range(2)]
    ce = np.einsum("egaj,egbj,eg->eab", gu, gu, dv)

    def assemble(blocks, rows, cols, shape):
        r = np.repeat(rows, cols.shape[1], axis=1).ravel()
        c = np.tile(cols, rows.shape[1]).ravel()
        return sp.coo_matrix((blocks.ravel(), (r, c)), shape=shape).tocsr()

    nq = len(corners)
    return Operators(corners, el_q,
                     assemble(le, el_q, el_q, (nq, nq)), assemble(me, el_q, el_q, (nq, nq)),
                     tuple(assemble(g, el_q, el, (nq, nn)) for g in ge),
                     assemble(ce, el, el, (nn, nn)))


class SecondGradient:
    """The regularisation of a mesh with double-stress modulus D ≥ 0 and penalty r > 0."""

    def __init__(self, mesh: RectangleMesh, D: float, r: float):
        if not (D >= 0 and np.isfinite(D)):
            raise ValueError(f"second gradient: D must be >= 0 (got {D})")
        if not (r > 0 and np.isfinite(r)):
            raise ValueError(f"second gradient: r must be > 0 (got {r})")
        self.mesh, self.D, self.r = mesh, float(D), float(r)
        self.ops = operators(mesh)
        self.A = (self.D * self.ops.L + self.r * self.ops.M).tocsc()   # (nq, nq) SPD
        self._lu = spla.splu(self.A)
        self._lam: float | None = None
        self._blocks: tuple | None = None    # the block system's constant parts, per free set

    @property
    def n_v(self) -> int:
        """Number of v unknowns (4 components × corner nodes)."""
        return 4 * len(self.ops.corners)

    # -- v and the force --------------------------------------------------------------------
    def bu(self, u: np.ndarray) -> np.ndarray:
        """B u as (nq, 4): column c = 2i + j holds r G_j u_i."""
        g0, g1 = self.ops.G
        return self.r * np.column_stack([g0 @ u[:, 0], g1 @ u[:, 0], g0 @ u[:, 1], g1 @ u[:, 1]])

    def relaxed_gradient(self, u: np.ndarray) -> np.ndarray:
        """v (nq, 4) minimising W for displacement u (nn, 2): A v = B u."""
        return self._lu.solve(self.bu(u))

    def force(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """f = ∂W/∂u (nn, 2) at v = v(u) (or the v given): r C u − Bᵀ v."""
        v = self.relaxed_gradient(u) if v is None else v
        g0, g1 = self.ops.G
        cu = self.ops.C @ u
        return self.r * np.column_stack([cu[:, 0] - g0.T @ v[:, 0] - g1.T @ v[:, 1],
                                         cu[:, 1] - g0.T @ v[:, 2] - g1.T @ v[:, 3]])

    def force_flat(self, u: np.ndarray) -> np.ndarray:
        """The force as a dof vector (2 nn,), dof 2·node + component."""
        return self.force(u).reshape(-1)

    def energy(self, u: np.ndarray, v: np.ndarray | None = None) -> float:
        """W(u, v) (v = v(u) when not given)."""
        v = self.relaxed_gradient(u) if v is None else v
        o, r = self.ops, self.r
        bu = self.bu(u)
        cu = o.C @ u
        w = self.D * np.sum(v * (o.L @ v)) + r * np.sum(v * (o.M @ v)) - 2.0 * np.sum(v * bu) \
            + r * np.sum(u * cu)
        return 0.5 * float(w)

    # -- the implicit scheme's system -------------------------------------------------------
    def coupling_matrix(self) -> sp.csr_matrix:
        """B (4 nq, 2 nn): v unknown c·nq + q, u dof 2·node + i."""
        nn = self.mesh.n_nodes
        g0, g1 = self.ops.G
        blocks = []
        for i in range(2):
            for g in (g0, g1):
                sel = sp.csr_matrix((np.ones(nn), (np.arange(nn), 2 * np.arange(nn) + i)),
                                    shape=(nn, 2 * nn))
                blocks.append(g @ sel)
        return (self.r * sp.vstack(blocks)).tocsr()

    def penalty_matrix(self) -> sp.csr_matrix:
        """r C on the dofs (2 nn, 2 nn)."""
        return (self.r * sp.kron(self.ops.C, sp.eye(2))).tocsr()

    def block_matrix(self, k_ff: sp.spmatrix, free: np.ndarray) -> sp.csc_matrix:
        """[[K_ff + r C_ff, −B_fᵀ], [−B_f, A ⊗ I4]]: its solution for a right-hand side
        [b; 0] is (K_ff + K_sg,ff)⁻¹ b with K_sg = r C − Bᵀ A⁻¹ B the condensed operator
        (Schur complement; A is SPD)."""
        key = np.asarray(free).tobytes()
        if self._blocks is None or self._blocks[0] != key:
            b = self.coupling_matrix()[:, free]
            self._blocks = (key, b, self.penalty_matrix()[free][:, free],
                            sp.kron(sp.eye(4), self.A), self.block_ordering(free))
        _, b, rc, a4, _ = self._blocks
        return sp.bmat([[k_ff + rc, -b.T], [-b, a4]]).tocsc()

    def block_ordering(self, free: np.ndarray) -> np.ndarray:
        """Nested-dissection order (n_f + n_v,) of the block system's unknowns (u_f, then v
        component-major): from the mesh alone, so every factorisation of a run (and of its
        resumption) eliminates in the same order."""
        el, nf, nq = self.mesh.elements, len(free), len(self.ops.corners)
        pos = np.full(self.mesh.n_dofs, -1)
        pos[free] = np.arange(nf)
        u_dofs = pos[(2 * el[:, :, None] + np.arange(2)).reshape(len(el), -1)]
        v_dofs = nf + (np.arange(4)[None, :, None] * nq + self.ops.el_q[:, None, :])
        dofs = np.concatenate([u_dofs, v_dofs.reshape(len(el), -1)], axis=1)
        xy = np.concatenate([self.mesh.nodes[np.asarray(free) // 2],
                             np.tile(self.mesh.nodes[self.ops.corners], (4, 1))])
        return nested_dissection(element_graph(dofs, nf + self.n_v), xy)

    def block_solve(self, k_ff: sp.spmatrix, free: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """(K_ff + K_sg,ff)⁻¹ rhs (n_f,) through the block system, factorised in
        :meth:`block_ordering`'s order. Symmetric mode keeps SuperLU's pivots on the diagonal
        while they are large enough (the system is symmetric; indefinite past a peak, where a
        small pivot is still exchanged), so the order it is given is the order it eliminates
        in: L + U are 9 × the matrix on 40 × 80, against 28 × with COLAMD."""
        m = self.block_matrix(k_ff, free)
        p = self._blocks[4]
        full = np.concatenate([rhs, np.zeros(self.n_v)])
        lu = spla.splu(m[p][:, p].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.01,
                       options={"SymmetricMode": True})
        x = np.empty_like(full)
        x[p] = lu.solve(full[p])
        return x[:len(rhs)]

    # -- the explicit scheme's time step ----------------------------------------------------
    def condensed_matvec(self, u: np.ndarray) -> np.ndarray:
        """K_sg u for a dof vector u (2 nn,)."""
        return self.force(u.reshape(-1, 2)).reshape(-1)

    def max_eigenvalue(self, inv_m: np.ndarray, free: np.ndarray) -> float:
        """λ_max(M⁻¹ K_sg) on the free dofs (M lumped, inv_m (2 nn,)): Lanczos (ARPACK) on
        M^{-1/2} K_sg M^{-1/2} from a fixed start vector, so the value is reproducible to the
        bit; computed once (K_sg is constant)."""
        if self._lam is not None:
            return self._lam
        idx = np.nonzero(free)[0]
        s = np.sqrt(inv_m[idx])
        n = 2 * self.mesh.n_nodes

        def mv(x):
            full = np.zeros(n)
            full[idx] = s * np.ravel(x)
            return s * self.condensed_matvec(full)[idx]

        op = spla.LinearOperator((len(idx), len(idx)), matvec=mv, dtype=float)
        v0 = np.ones(len(idx)) + 0.5 * np.cos(np.arange(len(idx)))
        lam = spla.eigsh(op, k=1, which="LA", v0=v0, tol=1e-8, return_eigenvectors=False,
                         ncv=min(len(idx), 40))
        # ARPACK's tolerance is relative: a margin of 1e-6 keeps the bound an upper one
        self._lam = float(lam[0]) * (1.0 + 1e-6)
        return self._lam

    # -- output ------------------------------------------------------------------------------
    def gauss_fields(self, u: np.ndarray) -> dict:
        """At the mesh's 2 × 2 Gauss points (ng): ``gp_sg_v`` (ng, 2, 2) v, ``gp_sg_tau``
        (ng, 2, 2, 2) the double stress τ_ijk = D ∂v_ij/∂X_k, ``gp_sg_misfit`` (ng,) |v − ∇u|
        (Frobenius), all on the reference configuration."""
        mesh, o = self.mesh, self.ops
        v = self.relaxed_gradient(u)
        pts, _ = gauss_square(2)
        nv, dnv = q4_shape(pts)
        dnu = q8.shape_grad(pts)
        jac = np.einsum("eai,gaj->egij", mesh.nodes[mesh.elements], dnu)
        inv = np.linalg.inv(jac)
        gu = np.einsum("gak,egkj->egaj", dnu, inv)                # (ne, 4, 8, 2)
        gv = np.einsum("gak,egkj->egaj", dnv, inv)                # (ne, 4, 4, 2)
        ve = v[o.el_q]                                            # (ne, 4, 4 comps)
        vg = np.einsum("ga,eac->egc", nv, ve).reshape(-1, 2, 2)
        grad_u = np.einsum("eai,egaj->egij", u[mesh.elements], gu).reshape(-1, 2, 2)
        tau = self.D * np.einsum("egak,eac->egck", gv, ve).reshape(-1, 2, 2, 2)
        mis = np.sqrt(np.sum((vg - grad_u) ** 2, axis=(1, 2)))
        return {"gp_sg_v": vg, "gp_sg_tau": tau, "gp_sg_misfit": mis}
