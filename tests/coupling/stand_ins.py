"""Test doubles for the coupling: an analytic stand-in for the REV behind the real shard
interface, and a count of this process's descendants (workers left alive)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from femdem_cli.coupling.shard import RevShard
from femdem_cli.dem.state import RevState
from femdem_cli.fem.materials_elastic import isotropic_operator, lame

E, NU = 400.0, 0.2


class ElasticShard:
    """Same operations as RevShard, but each "REV" is σ_r = σ_committed + C : h_r (linear
    elastic, E = 400, ν = 0.2), starting at −I. No DEM steps."""

    def __init__(self, states, material, point, threads=0):
        self.n = len(states)
        self._states = list(states)
        self.c = isotropic_operator(*lame(E, NU))
        self.committed = np.tile(-np.eye(2), (self.n, 1, 1))
        self.trial = None
        self.grains = np.array([st.n for st in states])

    def _sig(self, hs):
        m = hs.shape[0]
        return self.committed[:m] + (self.c @ hs.reshape(m, 4, 1)).reshape(m, 2, 2)

    def evaluate(self, hs):
        self.trial = self._sig(hs)
        m = hs.shape[0]
        return {"stress": self.trial.copy(), "status": np.zeros(m, np.int64),
                "steps": np.zeros(m, np.int64), "reached": np.ones(m, bool), "cn": np.zeros(m),
                "forced": np.zeros(m, np.int64)}

    def commit(self):
        self.committed, self.trial = self.trial, None

    def perturb(self, hs):
        m, k = hs.shape[:2]
        sig = (self.committed[:, None] + (self.c @ hs.reshape(m, k, 4, 1)).reshape(m, k, 2, 2))
        return {"stress": sig, "status": np.zeros((m, k), np.int64),
                "steps": np.zeros((m, k), np.int64), "forced": np.zeros((m, k), np.int64)}

    def operator(self, which, condensed):
        return np.tile(self.c, (self.n, 1, 1))

    def states(self):
        return [st.copy() for st in self._states]

    def load(self, states):
        self._states = list(states)


def dummy_states(n: int) -> list[RevState]:
    return [RevState.new(np.array([0.5]), np.array([[0.5, 0.5]]), np.eye(2)) for _ in range(n)]


def _is_resource_tracker(pid: int) -> bool:
    # multiprocessing's spawn context starts one resource tracker per parent, for the parent's
    # whole life (it exits with the parent): it is no worker
    try:
        return b"resource_tracker" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def descendants(pid: int | None = None) -> list[int]:
    """PIDs of every live descendant of ``pid`` (default: this process), from /proc, the
    multiprocessing resource tracker left out."""
    pid = os.getpid() if pid is None else pid
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if fields[0] == "Z":  # a zombie has exited; only its parent's wait() is missing
            continue
        children.setdefault(int(fields[1]), []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if not _is_resource_tracker(c):
                out.append(c)
            todo.append(c)
    return out


class DiesOnce(RevShard):
    """A REV shard whose first construction anywhere ends its worker's process (the marker
    file named by FEMDEM_TEST_DIE_ONCE, made first, lets the next ones live)."""

    def __init__(self, *args):
        try:
            Path(os.environ["FEMDEM_TEST_DIE_ONCE"]).open("x").close()
        except FileExistsError:
            super().__init__(*args)
            return
        os._exit(1)
