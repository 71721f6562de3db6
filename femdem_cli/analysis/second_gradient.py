"""The second-gradient regularisation of a fem_biaxial result (``fem.regularisation``,
fem/second_gradient.py): its parameters from the stored config and the scalar fields the
result's per-Gauss-point ``gp_sg_*`` rows give.

Shapes: ng Gauss points; ``gp_sg_v`` (k, ng, 2, 2) the relaxed gradient v_ij ≈ ∂u_i/∂X_j,
``gp_sg_tau`` (k, ng, 2, 2, 2) the double stress τ_ijk = D ∂v_ij/∂X_k, ``gp_sg_misfit`` (k, ng)
|v − ∇u| (Frobenius), all on the reference configuration.
"""

from __future__ import annotations

import numpy as np

from femdem_cli.analysis.runs import stored_config

FIELDS = ("v_shear", "tau_norm", "misfit")


def settings(result) -> dict | None:
    """{"D": D, "r": r} of a run made with ``fem.regularisation: {kind: second_gradient}``,
    None for any other (no key, kind none, or an unreadable config)."""
    reg = (stored_config(result).get("fem") or {}).get("regularisation") or {}
    if not isinstance(reg, dict) or reg.get("kind") != "second_gradient":
        return None
    return {"D": float(reg["D"]), "r": float(reg["r"])}


def has_fields(result) -> bool:
    return all(f"gp_sg_{k}" in result.fields for k in ("v", "tau", "misfit"))


def shear(v: np.ndarray) -> np.ndarray:
    """(n,) in-plane shear strain of sym(v), ½ γ_max = √(((v_xx − v_yy)/2)² + ε_xy²): the
    radius of Mohr's circle of the strain v stands for, frame-invariant; v (n, 2, 2)."""
    v = np.asarray(v, dtype=float)
    return np.hypot(0.5 * (v[:, 0, 0] - v[:, 1, 1]), 0.5 * (v[:, 0, 1] + v[:, 1, 0]))


def gauss_scalars(result, k: int) -> dict[str, np.ndarray]:
    """Row k's scalar fields, (ng,) each: ``v_shear`` (:func:`shear` of v), ``tau_norm`` |τ|
    (Frobenius over its 8 components, as the XDMF sidecar's sg_tau_norm) and ``misfit``
    |v − ∇u|."""
    tau = np.asarray(result.fields["gp_sg_tau"][k], dtype=float)
    return {"v_shear": shear(result.fields["gp_sg_v"][k]),
            "tau_norm": np.sqrt(np.sum(tau.reshape(len(tau), -1) ** 2, axis=1)),
            "misfit": np.asarray(result.fields["gp_sg_misfit"][k], dtype=float)}
