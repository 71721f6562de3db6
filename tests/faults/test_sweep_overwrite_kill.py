"""A killed ``sweep --overwrite`` never touches the existing sweep (issue 19, item 1).

Before: a first ``--overwrite`` left its runs in ``<stem>.h5.runs/`` (and the stale
``<stem>.runs/``); a second one emptied ``.h5.runs`` first, so killing it left the old
``a2.h5`` byte for byte but pointing at run files that were gone. Now a replacement works in a
folder the old result does not refer to, and the rename of the finished file replaces both.
The test kills ``--overwrite`` at seeded moments (a random run, a random delay into it) and
checks the old result and every file it refers to byte for byte, then lets one finish.
"""

from __future__ import annotations

import random
import signal
import time
from pathlib import Path

import h5py
import pytest
import yaml

from tests.faults.conftest import BX, SMOKE, sets
from tests.faults.helpers import femdem, here, kill, read_until

RUNS = 3  # reference + 2 grid points


def _config(tmp_path, selected) -> Path:
    base = yaml.safe_load((SMOKE / "dem_biaxial.yaml").read_text())
    # runs long enough (0.7-1 s each on a quiet 2-core machine; at 1 % strain and IN 1e-4
    # they took 0.1 s there, and the seeded kills, up to 0.3 s into a run, came after the end)
    base.update(revs=str(selected), labels=["PF-A"], max_axial_strain=0.04,
                sample_every=1.0e-3)
    p = tmp_path / "a2.yaml"
    p.write_text(yaml.safe_dump({"name": "a2", "experiment": "dem-biaxial", "base": base,
                                 "grid": {"IN": [6.0e-5, 8.0e-5]},
                                 "reference": {"name": "ref", "set": {"IN": 5.0e-5}}}))
    return p


def referred(out: Path) -> dict[str, bytes]:
    """The result and every file it refers to, by path relative to its folder: their bytes."""
    files = {out.name: out.read_bytes()}
    with h5py.File(out) as f:
        for g in f["runs"].values():
            rel = g.attrs["result"]
            rel = rel.decode() if isinstance(rel, bytes) else str(rel)
            files[rel] = (out.parent / rel).read_bytes()  # missing: KeyError-free failure
    return files


def test_killed_overwrites_leave_the_old_sweep_whole(tmp_path, smoke_files):
    cfg = _config(tmp_path, smoke_files[1])
    out = tmp_path / "r" / "a2.h5"
    r = here("sweep", cfg, "--out", out)
    assert r.returncode == 0, r.stderr
    r = here("sweep", cfg, "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    first = referred(out)
    assert len(first) == 1 + RUNS
    # the runs' folder the result refers to is the only one left
    folders = sorted(p.name for p in out.parent.iterdir() if p.is_dir())
    assert folders == sorted({k.split("/")[0] for k in first if "/" in k})

    rng = random.Random(1901)
    landed = 0
    for attempt in range(5):
        k = rng.randint(1, RUNS)
        delay = rng.uniform(0.0, 0.3)  # into run k (a run takes 0.7-1 s)
        p = femdem("sweep", cfg, "--out", out, "--overwrite")
        read_until(p, f"run {k}/{RUNS}", 1, timeout=300)
        time.sleep(delay)
        if p.poll() is None:
            kill(p, signal.SIGKILL)
        else:
            p.communicate()
        if out.read_bytes() != first[out.name]:
            # the kill came after the new result was renamed into place: it is whole
            with h5py.File(out) as f:
                assert f.attrs["status"] == "completed"
            first = referred(out)  # (every file it refers to exists)
            continue
        landed += 1
        assert referred(out) == first, (attempt, k, delay)
    assert landed >= 2  # kills that came while the replacement was under way

    # a killed replacement continued with --resume finishes in its own folder, then takes the
    # place of the old result; the old folder goes
    p = femdem("sweep", cfg, "--out", out, "--overwrite")
    read_until(p, f"run 2/{RUNS}", 1, timeout=300)
    kill(p, signal.SIGKILL)
    assert referred(out) == first
    r = here("sweep", cfg, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    resumed = referred(out)
    used = {k.split("/")[0] for k in resumed if "/" in k}
    assert used != {k.split("/")[0] for k in first if "/" in k}
    assert sorted(p.name for p in out.parent.iterdir() if p.is_dir()) == sorted(used)

    r = here("sweep", cfg, "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    last = referred(out)  # every file the new result refers to exists
    folders = sorted(p.name for p in out.parent.iterdir() if p.is_dir())
    assert folders == sorted({k.split("/")[0] for k in last if "/" in k})
    assert not list(out.parent.glob("*.part"))


def _state(out: Path, sides: tuple[str, ...]) -> dict[str, bytes | None]:
    names = (out.name,) + tuple(out.stem + s for s in sides)
    return {n: ((out.parent / n).read_bytes() if (out.parent / n).exists() else None)
            for n in names}


@pytest.mark.parametrize("command", ["dem-biaxial", "fem-biaxial"])
def test_killed_overwrites_of_other_commands_leave_the_old_result_whole(tmp_path, smoke_files,
                                                                          command):
    """The same for a batch result (dem-biaxial) and a result with side files (fem-biaxial:
    .xdmf and its .xdmf.h5): after a SIGKILL at a seeded moment of an --overwrite, the result
    and its side files are all the old ones, or (a kill after the commit) all the new ones."""
    out = tmp_path / "r.h5"
    if command == "dem-biaxial":
        args = ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", smoke_files[1],
                *sets(BX), "--out", out]
        sides, marker, last = (), "dem-biaxial: {k}/6", 5  # six tests
    else:
        args = ["fem-biaxial", SMOKE / "fe_elastic.yaml", "--set", "loading.max_axial_strain=0.06",
                "--out", out]  # about 1.5 s of steps
        sides, marker, last = (".xdmf", ".xdmf.h5"), "step {k} ", 30  # 30 steps or more
    assert here(*args).returncode in (0, 1)
    old = _state(out, sides)
    assert all(v is not None for v in old.values())
    rng = random.Random(sum(map(ord, command)) + 19)  # the same moments in every process
    landed = 0
    for attempt in range(4):
        p = femdem(*args, "--overwrite")
        read_until(p, marker.format(k=rng.randint(1, last)), 1, timeout=300)
        time.sleep(rng.uniform(0.0, 0.05))
        if p.poll() is None:
            kill(p, signal.SIGKILL)
        else:
            p.communicate()
        now = _state(out, sides)
        if now[out.name] != old[out.name]:  # committed before the kill: the new result whole
            assert all(v is not None for v in now.values()), attempt
            old = now
            continue
        landed += 1
        assert now == old, attempt
    assert landed >= 2
