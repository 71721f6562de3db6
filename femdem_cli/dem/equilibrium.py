"""The equilibrium criteria and the six levels of paper Table I.

Criteria (computed after a step whose contact loop ran with ``measure``):
  0 E*: relative kinetic energy of the grains with a contact, see ``engine.kinetic_estar``;
  1 fraction of sliding contacts, |f_t| >= (1 - 1e-9) mu f_n;
  2 fraction of grains (of all grains) with exactly one contact;
  3 max over grains with >= 2 contacts of |resultant force| / smallest contact-force magnitude.
Also reported: 4 number of contacts, 5 grains with a contact, 6 rattlers (no contact),
7 the kinetic energy of all grains and 8 the mechanical energy (kinetic + elastic springs), both
per grain in units of P d^2: the blow-up and energy-growth checks use them.
The minimum number of iterations of Table I (10 000 for every level) is a caller's parameter.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.engine import kinetic_estar
from femdem_cli.dem.kernel_state import ST_CONTACTS, ST_ELASTIC, ST_SLIDING

# level -> (max E*, max sliding fraction, max single-contact fraction, max force ratio)
LEVELS = np.array([
    [1.0e-2, 0.10, 0.10, 1.0e-2],
    [1.0e-5, 0.10, 0.10, 1.0e-2],
    [1.0e-8, 0.10, 0.10, 1.0e-2],
    [1.0e-8, 0.10, 0.10, 1.0e-2],
    [1.0e-8, 0.01, 0.01, 1.0e-2],
    [1.0e-8, 0.00, 0.00, 1.0e-6],
])
CRITERIA = ("kinetic_energy", "sliding_fraction", "single_contact_fraction", "force_ratio",
            "contacts", "grains_in_contact", "rattlers", "kinetic_energy_all",
            "mechanical_energy")
N_CRIT = len(CRITERIA)
# criteria indices (the order of CRITERIA)
(C_KINETIC, C_SLIDING, C_SINGLE, C_RATIO, C_CONTACTS, C_GRAINS, C_RATTLERS, C_KINETIC_ALL,
 C_MECHANICAL) = range(N_CRIT)


@njit(cache=True)
def criteria(ks, prm, out):
    """Fill out (N_CRIT,) from the last measured step of kernel state ks."""
    F, ncont, fmin, stats = ks.F, ks.ncont, ks.fmin, ks.stats
    n = F.shape[0]
    estar, nc_grains, e_all = kinetic_estar(ks, prm)
    single = 0
    ratio = 0.0
    for i in range(n):
        c = ncont[i]
        if c == 1:
            single += 1
        elif c >= 2:
            res = np.sqrt(F[i, 0] ** 2 + F[i, 1] ** 2)
            if fmin[i] > 0.0:
                q = res / fmin[i]
            else:
                q = np.inf
            if q > ratio:
                ratio = q
    ncontacts = stats[ST_CONTACTS]
    out[C_KINETIC] = estar
    out[C_SLIDING] = stats[ST_SLIDING] / ncontacts if ncontacts > 0 else 0.0
    out[C_SINGLE] = single / n
    out[C_RATIO] = ratio
    out[C_CONTACTS] = ncontacts
    out[C_GRAINS] = nc_grains
    out[C_RATTLERS] = n - nc_grains
    out[C_KINETIC_ALL] = e_all
    out[C_MECHANICAL] = e_all + stats[ST_ELASTIC] / (n * prm.pressure * prm.dmean ** 2)


@njit(cache=True)
def level_met(crit, level):
    """True when the criteria meet equilibrium level 0..5 (Table I)."""
    lim = LEVELS[level]
    return (crit[C_KINETIC] <= lim[0] and crit[C_SLIDING] <= lim[1]
            and crit[C_SINGLE] <= lim[2] and crit[C_RATIO] <= lim[3])


def criteria_dict(crit: np.ndarray) -> dict:
    return {k: float(x) for k, x in zip(CRITERIA, crit)}


def coordination_number(contacts, grains_in_contact):
    """CN = 2 N_c / n_c (paper 3.3): contacts carrying force over grains with a contact; 0 when
    no grain has one. Works on scalars and arrays."""
    contacts = np.asarray(contacts, dtype=float)
    grains = np.asarray(grains_in_contact, dtype=float)
    cn = np.where(grains > 0, 2.0 * contacts / np.maximum(grains, 1.0), 0.0)
    return float(cn) if cn.ndim == 0 else cn
