"""The one table of tangent methods (``fem.tangent.method``, SPEC §6).

Each method is split into *when* C is asked for — the Newton operator policy
(``fem/newton.py``, ``OPERATORS``) — and *how* a DEM law computes it (``coupling/rev_law.py``):

* ``perturbation_averaged``: perturbation, ``averaged_first_n`` over ``fem.tangent.n_steps``
  (the paper's modified Newton);
* ``perturbation_every_step``: perturbation, ``every_step``;
* ``perturbation_every_iteration``: perturbation, ``exact`` (full Newton);
* ``contact_stiffness`` / ``condensed``: from the contact list, ``exact`` (they cost no DEM, so
  every iterate gets the operator of its trial state);
* ``elastic``: perturbation at the initial state, ``initial`` (frozen).

On verification (non-DEM) materials the law's exact tangent stands in for every "how". The
explicit scheme asks for no tangent (its time step uses the law's ``stiffness_bound``).
"""

from __future__ import annotations

from femdem_cli.fem.newton import OPERATORS

# how a DEM law computes C
HOWS = ("perturbation", "contact_stiffness", "condensed")

# method -> (operator policy, how)
METHODS = {
    "perturbation_averaged": ("averaged_first_n", "perturbation"),
    "perturbation_every_step": ("every_step", "perturbation"),
    "perturbation_every_iteration": ("exact", "perturbation"),
    "contact_stiffness": ("exact", "contact_stiffness"),
    "condensed": ("exact", "condensed"),
    "elastic": ("initial", "perturbation"),
}
TANGENT_METHODS = tuple(METHODS)
assert all(p in OPERATORS and h in HOWS for p, h in METHODS.values())


def policy_of(method: str) -> str:
    return METHODS[method][0]


def how_of(method: str) -> str:
    return METHODS[method][1]
