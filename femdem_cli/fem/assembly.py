"""Updated-Lagrangian plane-strain residual and consistent stiffness, vectorised over elements.

Per step, on the step-start configuration x_n: ∇_n N and dv_n (once). Per iterate of the step
increment Δu: h = ∂Δu/∂x_n, ΔF = I + h, ∇_x N = ∇_n N·ΔF⁻¹, dv = det ΔF·dv_n and

    R_a = ∫ σ·∇_x N_a dv + R_pressure       (the platens act through constrained dofs)
    K[a i, b m] = ∫ N_a,j D_ijmp N_b,p dv + K_p,
    D_ijmp = C_ijmq ΔF_pq + σ_ij δ_mp − δ_jm σ_ip,

the exact derivative of R when C = ∂σ/∂h (the last two terms are the geometric terms of SPEC §6:
σ_ij N_a,j N_b,m − σ_ij N_a,m N_b,j). Arrays are grouped (ne, 4, ...) by element and Gauss point;
dofs are 2·node + component.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.follower import follower_residual, follower_stiffness
from femdem_cli.fem.mesh import RectangleMesh
from femdem_cli.fem.quadrature import gauss_square

_I = np.eye(2)


@dataclass
class StepGeometry:
    """Step-start (x_n) quantities: grad_n (ne, 4, 8, 2) = ∂N_a/∂x_n, dv_n (ne, 4)."""
    x_n: np.ndarray
    grad_n: np.ndarray
    dv_n: np.ndarray


@dataclass
class Kinematics:
    """One iterate: h, ΔF, ΔF⁻¹ (ne, 4, 2, 2); grad_x (ne, 4, 8, 2); dv (ne, 4); J = det ΔF (ne, 4)."""
    h: np.ndarray
    dF: np.ndarray
    grad_x: np.ndarray
    dv: np.ndarray
    J: np.ndarray


def step_geometry(x_n: np.ndarray, elements: np.ndarray) -> StepGeometry:
    pts, wts = gauss_square(2)
    dn = q8.shape_grad(pts)                                  # (4, 8, 2)
    xe = x_n[elements]                                       # (ne, 8, 2)
    jac = np.einsum("eai,gaj->egij", xe, dn)                 # dx_i/dξ_j
    det = np.linalg.det(jac)
    grad = np.einsum("gak,egkj->egaj", dn, np.linalg.inv(jac))
    return StepGeometry(x_n, grad, det * wts)


def kinematics(geo: StepGeometry, du_e: np.ndarray) -> Kinematics:
    """du_e (ne, 8, 2) element nodal increments -> iterate kinematics."""
    h = np.einsum("eai,egaj->egij", du_e, geo.grad_n)
    dF = h + _I
    J = dF[..., 0, 0] * dF[..., 1, 1] - dF[..., 0, 1] * dF[..., 1, 0]
    Js = np.where(J > 0, J, 1.0)                             # inverted points are caught by the caller
    inv = np.stack([np.stack([dF[..., 1, 1], -dF[..., 0, 1]], -1),
                    np.stack([-dF[..., 1, 0], dF[..., 0, 0]], -1)], -2) / Js[..., None, None]
    grad_x = geo.grad_n @ inv
    return Kinematics(h, dF, grad_x, J * geo.dv_n, J)


def internal_force(sig: np.ndarray, kin: Kinematics) -> np.ndarray:
    """f_e (ne, 8, 2) = Σ_g σ_ij N_a,j dv."""
    return np.einsum("egij,egaj,eg->eai", sig, kin.grad_x, kin.dv)


def element_stiffness(sig: np.ndarray, C: np.ndarray, kin: Kinematics) -> np.ndarray:
    """K_e (ne, 16, 16), local dof 2·a + i. sig (ne, 4, 2, 2); C (ne, 4, 4, 4)."""
    ne = sig.shape[0]
    c = C.reshape(ne, 4, 2, 2, 2, 2)
    d = np.einsum("egijmq,egpq->egijmp", c, kin.dF)
    d += np.einsum("egij,mp->egijmp", sig, _I)
    d -= np.einsum("jm,egip->egijmp", _I, sig)
    bw = kin.grad_x * kin.dv[..., None, None]
    t = np.einsum("egaj,egijmp->egaimp", bw, d)
    return np.einsum("egaimp,egbp->eaibm", t, kin.grad_x).reshape(ne, 16, 16)


class Assembler:
    """Residual and free-dof stiffness for a mesh, a constrained-dof mask and a lateral pressure.

    The sparsity pattern of K_ff (CSC, for splu) and the scatter maps are built once.
    """

    def __init__(self, mesh: RectangleMesh, fixed: np.ndarray, pressure: float):
        self.mesh = mesh
        self.ndof = mesh.n_dofs
        self.fixed = np.asarray(fixed, dtype=bool)
        self.free = np.nonzero(~self.fixed)[0]
        self.constrained = np.nonzero(self.fixed)[0]
        self.pressure = float(pressure)
        el, ed = mesh.elements, mesh.lateral_edges
        self.el_dofs = (2 * el[:, :, None] + np.arange(2)).reshape(len(el), 16)
        self.edge_dofs = (2 * ed[:, :, None] + np.arange(2)).reshape(len(ed), 6)
        self.k_pressure = follower_stiffness(len(ed), self.pressure)

        rows = np.concatenate([np.repeat(self.el_dofs, 16, axis=1).ravel(),
                               np.repeat(self.edge_dofs, 6, axis=1).ravel()])
        cols = np.concatenate([np.tile(self.el_dofs, 16).ravel(), np.tile(self.edge_dofs, 6).ravel()])
        nf = len(self.free)
        pos = -np.ones(self.ndof, dtype=np.int64)
        pos[self.free] = np.arange(nf)
        rf, cf = pos[rows], pos[cols]
        self._sel = np.nonzero((rf >= 0) & (cf >= 0))[0]
        keys, self._inv = np.unique(cf[self._sel] * nf + rf[self._sel], return_inverse=True)
        self._indices = (keys % nf).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(keys // nf, minlength=nf))]).astype(np.int32)
        self._nnz = len(keys)
        self.nf = nf

    # -- geometry and kinematics -------------------------------------------------------------
    def geometry(self, x_n: np.ndarray) -> StepGeometry:
        return step_geometry(x_n, self.mesh.elements)

    def kinematics(self, geo: StepGeometry, du: np.ndarray) -> Kinematics:
        """du (nn, 2) nodal step increment."""
        return kinematics(geo, du[self.mesh.elements])

    # -- residual ------------------------------------------------------------------------------
    def residual(self, geo: StepGeometry, kin: Kinematics, sig: np.ndarray, du: np.ndarray) -> np.ndarray:
        """R (ndof,) = internal − external at x = x_n + du; sig (ne, 4, 2, 2)."""
        r = np.bincount(self.el_dofs.ravel(), internal_force(sig, kin).ravel(), self.ndof)
        fp = follower_residual(geo.x_n + du, self.mesh.lateral_edges, self.pressure)
        return r + np.bincount(self.edge_dofs.ravel(), fp.ravel(), self.ndof)

    # -- stiffness -----------------------------------------------------------------------------
    def element_matrices(self, kin: Kinematics, sig: np.ndarray, C: np.ndarray) -> np.ndarray:
        return element_stiffness(sig, C, kin)

    def free_matrix(self, ke: np.ndarray) -> sp.csc_matrix:
        """K_ff (nf, nf) CSC from element matrices (ne, 16, 16) and the constant pressure stiffness."""
        vals = np.concatenate([ke.ravel(), self.k_pressure.ravel()])
        data = np.bincount(self._inv, vals[self._sel], self._nnz)
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(self.nf, self.nf))

    def matvec(self, ke: np.ndarray, v: np.ndarray) -> np.ndarray:
        """K·v (ndof,) for the full matrix, element by element (used for the K_fc·Δu_c predictor)."""
        y = np.einsum("erc,ec->er", ke, v[self.el_dofs])
        yp = np.einsum("erc,ec->er", self.k_pressure, v[self.edge_dofs])
        return (np.bincount(self.el_dofs.ravel(), y.ravel(), self.ndof)
                + np.bincount(self.edge_dofs.ravel(), yp.ravel(), self.ndof))

    def full_matrix(self, ke: np.ndarray) -> sp.csr_matrix:
        """The whole K (ndof, ndof) (tests and diagnostics only)."""
        rows = np.concatenate([np.repeat(self.el_dofs, 16, axis=1).ravel(),
                               np.repeat(self.edge_dofs, 6, axis=1).ravel()])
        cols = np.concatenate([np.tile(self.el_dofs, 16).ravel(), np.tile(self.edge_dofs, 6).ravel()])
        vals = np.concatenate([ke.ravel(), self.k_pressure.ravel()])
        return sp.coo_matrix((vals, (rows, cols)), shape=(self.ndof, self.ndof)).tocsr()
