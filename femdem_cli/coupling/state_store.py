"""REV states packed as a few flat arrays (one HDF5 dataset each, not eight per REV).

``pack(states)`` -> dict: ``grains (B,)`` grain counts, ``pairs (B,)`` live pair counts,
``radius, position, velocity, spin`` concatenated over grains, ``cell (B, 2, 2)``,
``pair_i, pair_j, pair_ft`` concatenated over live pairs, and the Gear derivatives when present.
``unpack`` is its exact inverse (bitwise; pair capacity is rebuilt by ``RevState.from_arrays``).
"""

from __future__ import annotations

import numpy as np

from femdem_cli.dem.state import RevState

_GRAIN = ("radius", "position", "velocity", "spin", "acc", "jerk", "wacc", "wjerk")
_PAIR = ("pair_i", "pair_j", "pair_ft")


def pack(states: list[RevState]) -> dict:
    arrays = [st.to_arrays() for st in states]
    out = {"grains": np.array([st.n for st in states], np.int64),
           "pairs": np.array([st.npair for st in states], np.int64),
           "cell": np.stack([a["cell"] for a in arrays])}
    for k in _GRAIN + _PAIR:
        if k in arrays[0]:
            out[k] = np.concatenate([a[k] for a in arrays])
    return out


def unpack(d: dict) -> list[RevState]:
    g = np.concatenate([[0], np.cumsum(d["grains"])])
    p = np.concatenate([[0], np.cumsum(d["pairs"])])
    states = []
    for b in range(len(d["grains"])):
        a = {k: d[k][g[b]:g[b + 1]] for k in _GRAIN if k in d}
        a.update({k: d[k][p[b]:p[b + 1]] for k in _PAIR})
        a["cell"] = d["cell"][b]
        states.append(RevState.from_arrays(a))
    return states
