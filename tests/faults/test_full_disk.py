"""A full disk loses nothing (issue 29, item 1).

Before: ``fem-biaxial --overwrite`` onto a full tmpfs segfaulted (exit 139, thousands of h5py
lines) and left the old ``.xdmf.h5`` damaged; with a little more room, exit 3 and megabytes of
``.part`` files; a fresh run left ``y.xdmf.part``. Now a result and its side files are
replaced together, only once all are complete: whatever fills the disk, the old result and
its side files keep their bytes, nothing this run wrote beside them stays (no ``.part``,
``.tmp``, lock or runs' folder), and stderr is one line naming the file: exit 2 when the disk
is full before the run starts, 1 when it fills during the run.

Two ways to fill a disk: a small tmpfs (CI runs as root; skipped where mounting is refused),
filled to the byte before the run or the moment the replacement appears; and, needing no
privilege, the writer itself failing with ENOSPC at its N-th write.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import h5py
import pytest
import yaml

from femdem_cli.io import disk
from tests.faults.conftest import BX, GEN, SMOKE, sets
from tests.faults.helpers import here, one_line, run

SIDES = {"select": (".table3.md", ".table3.csv"), "fem-biaxial": (".xdmf", ".xdmf.h5")}
# a 16 x 32 mesh, 41 rows: a result of 6.8 MB and a sidecar of 14 MB, each more than MIN_FREE
# (4 MiB) beyond which a run starts, so the disk can fill in the middle of writing either;
# written twice, at row 0 and at the end, however slow the machine (no periodic write between)
BIG_FEM = ["mesh.nx=16", "mesh.ny=32", "fem.checkpoint_every=3600", "fem.max_step=5.0e-4"]


@pytest.fixture
def small_disk(tmp_path):
    """Mount a tmpfs of the given size (MiB) on a fresh folder; unmounted at the end."""
    mounted = []

    def mount(mib: int) -> Path:
        d = tmp_path / f"disk{len(mounted)}"
        d.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={mib}m", "tmpfs", str(d)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a small tmpfs here: {r.stderr.strip()}")
        mounted.append(d)
        return d

    yield mount
    for d in mounted:
        subprocess.run(["umount", str(d)], capture_output=True)


def fill(folder: Path, leave: int = 0) -> None:
    """Fill the disk of ``folder`` until ``leave`` bytes (rounded to 64 KiB) are free."""
    chunk = b"\0" * 65536
    with open(folder / f"filler{time.monotonic_ns()}", "wb", buffering=0) as fh:
        try:
            while (disk.free_bytes(folder) or 0) > leave + len(chunk):
                fh.write(chunk)
            if not leave:
                while True:
                    fh.write(chunk[:4096])
        except OSError as exc:
            assert exc.errno == errno.ENOSPC


def fill_when(path: Path, delay: float) -> threading.Thread:
    """Fill the disk of ``path`` ``delay`` s after ``path`` appears (a run's replacement)."""
    def go():
        end = time.monotonic() + 120
        while not path.exists() and time.monotonic() < end:
            time.sleep(0.002)
        time.sleep(delay)
        fill(path.parent)

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t


def _sweep_config(folder: Path, selected: Path) -> Path:
    base = yaml.safe_load((SMOKE / "dem_biaxial.yaml").read_text())
    base.update(revs=str(selected), labels=["PF-A"], max_axial_strain=0.02)
    p = folder.parent / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "sw", "experiment": "dem-biaxial", "base": base,
                                 "grid": {"IN": [6.0e-4, 8.0e-4, 1.0e-3]},
                                 "reference": {"name": "ref", "set": {"IN": 5.0e-4}}}))
    return p


def command(name: str, out: Path, smoke_files, extra=()) -> list:
    """``name``'s arguments; ``smoke_files`` (revs.h5, selected.h5): None for fem-biaxial."""
    if name == "fem-biaxial":
        return ["fem-biaxial", SMOKE / "fe_elastic.yaml", "--out", out, *sets(extra)]
    revs, selected = smoke_files
    if name == "generate-revs":
        return ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN), *extra]
    if name == "select":
        return ["select", revs, "--out", out, *extra]
    if name == "dem-biaxial":
        return ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", selected, "--out", out,
                *sets(BX), *extra]
    if name == "sweep":
        return ["sweep", _sweep_config(out.parent, selected), "--out", out, *extra]
    raise KeyError(name)


def state(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` but the fillers: its bytes, by relative path."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.name.startswith("filler")}


def assert_nothing_lost(folder: Path, before: dict, line: str, out: Path) -> None:
    """The old result and every file beside it keep their bytes; nothing new is left."""
    assert str(out) in line or str(out.parent) in line, line
    assert state(folder) == before, sorted(set(state(folder)) ^ set(before))


COMMANDS = ["generate-revs", "select", "dem-biaxial", "fem-biaxial", "sweep"]


@pytest.mark.parametrize("name", COMMANDS)
def test_overwrite_onto_a_full_disk_is_refused_before_the_run(small_disk, smoke_files, name):
    d = small_disk(16)
    out = d / "r.h5"
    args = command(name, out, smoke_files)
    r = run(*args, "-q", timeout=600)
    assert r.returncode in (0, 1), r.stderr  # (a sweep's failed grid point is exit 0 too)
    before = state(d)
    fill(d)
    r = run(*args, "--overwrite", "-q", timeout=600)
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith(f"error: {out}: only ") and "left on its disk" in line
    assert_nothing_lost(d, before, line, out)


@pytest.mark.parametrize("name", ["generate-revs", "dem-biaxial", "sweep"])
def test_a_disk_that_fills_during_an_overwrite_leaves_the_old_result(small_disk, smoke_files,
                                                                      name):
    """The disk fills (another process) a moment after the replacement starts: exit 1, one
    line naming the file, the old result and its runs as they were, the replacement gone."""
    d = small_disk(16)
    out = d / "r.h5"
    args = command(name, out, smoke_files)
    r = run(*args, "-q", timeout=600)
    assert r.returncode in (0, 1), r.stderr
    before = state(d)
    filler = fill_when(out.with_name(out.name + ".part"), delay=0.3)
    r = run(*args, "--overwrite", "-q", timeout=600)
    filler.join(timeout=60)
    assert r.returncode == 1, r.stderr
    line = one_line(r.stderr)
    assert line.startswith("run failed: ") and "left on its disk" in line
    assert f"the unfinished replacement is removed: {out}" in line
    assert_nothing_lost(d, before, line, out)


@pytest.fixture(scope="module")
def big_fem(tmp_path_factory) -> tuple[Path, int, int]:
    """The big fem-biaxial run, once, on a roomy disk: (its folder, holding y.h5 and its
    sidecar; the result's bytes; the sidecar data's bytes). Run in this process: its
    process is not the subject, only its files and their sizes."""
    folder = tmp_path_factory.mktemp("big_fem")
    out = folder / "y.h5"
    r = here(*command("fem-biaxial", out, None, BIG_FEM), "-q")
    assert r.returncode == 0, r.stderr
    return folder, out.stat().st_size, out.with_suffix(".xdmf.h5").stat().st_size


@pytest.mark.xdist_group("big_fem")   # one test process: the big run made once
@pytest.mark.parametrize("where", ["result", "sidecar"])
@pytest.mark.parametrize("fresh", [False, True])
def test_fem_biaxial_on_a_disk_that_fills_while_it_writes(small_disk, big_fem, where, fresh):
    """The disk is left with room to start, but not for what the run writes: the result's
    checkpoint (written beside the file it replaces, then renamed) or, once the result is
    written, its ParaView sidecar. An overwrite changes nothing; a fresh run keeps what it
    finished: its last checkpoint (a file --resume continues), or a complete result that
    lacks only the sidecar, whose line says how to write it."""
    d = small_disk(40)
    folder, result, sidecar = big_fem
    out = d / "y.h5"
    args = command("fem-biaxial", out, None, BIG_FEM)
    if not fresh:   # the old result: that run's files (what the same run here would write)
        for p in sorted(folder.iterdir()):
            shutil.copyfile(p, d / p.name)
    before = state(d)
    # room to start (row 0's small file) but not for the whole result written at the end (a
    # checkpoint is written beside the file it replaces: both on the disk at once); the
    # sidecar's data once the result is in place
    leave = (max(disk.MIN_FREE, result // 2) if where == "result"
             else 2 * result + (sidecar - result) // 2)
    assert leave < result if where == "result" else 2 * result < leave < result + sidecar
    fill(d, leave)
    r = run(*args, *(["--overwrite"] if not fresh else []), "-q", timeout=600)
    assert r.returncode == 1, r.stderr
    line = one_line(r.stderr)
    assert line.startswith("run failed: ") and "no space left on its disk" in line
    written = (f"{out.with_suffix('.xdmf')}: cannot write the ParaView sidecar" if where == "sidecar"
               else f"{out}.part.tmp:" if not fresh else f"{out}.tmp:")
    assert written in line, line
    if not fresh:
        assert_nothing_lost(d, before, line, out)
        return
    left = sorted(state(d))
    assert left == ["y.h5"], left  # no sidecar, no .tmp, no .part, no lock
    with h5py.File(out, "r") as f:
        status = f.attrs["status"]
    if where == "sidecar":
        assert status == "completed"
        assert f"python -m femdem_cli.io.xdmf {out}" in line
    else:  # the last checkpoint: a killed run's file, which --resume continues
        assert status == "running" and "--resume continues it" in line


# ---- no privilege needed: the writer's N-th write fails -------------------------------------

class _Full:
    """``open`` for io/disk.py whose ``fail_at``-th file (1-based) raises ENOSPC on write."""

    def __init__(self, fail_at: int):
        self.fail_at, self.calls = fail_at, 0

    def __call__(self, path, mode="r", *a, **kw):
        fh = open(path, mode, *a, **kw)
        self.calls += 1
        if self.calls != self.fail_at:
            return fh
        real = fh.write

        def write(data):
            real(data[: len(data) // 2])   # part of it reached the disk, as on a full one
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        fh.write = write
        return fh


def _in_process(cli, monkeypatch, args, fail_at: int):
    full = _Full(fail_at)
    monkeypatch.setattr(disk, "open", full, raising=False)
    r = cli(*args)
    monkeypatch.undo()
    return r, full.calls


@pytest.mark.parametrize("name", ["fem-biaxial", "select"])
def test_every_write_of_an_overwrite_that_fails_changes_nothing(cli, tmp_path, smoke_files,
                                                                monkeypatch, name):
    """fem-biaxial writes its result (row 0, the end) and the two sidecar files; select its
    result and two tables: whichever of them meets the full disk, the old files stand."""
    out = tmp_path / "r.h5"
    args = command(name, out, smoke_files, ())
    assert cli(*args, "-q").exit_code == 0
    r, writes = _in_process(cli, monkeypatch, [*args, "--overwrite", "-q"], 0)  # none fails
    assert r.exit_code == 0, r.output
    # the result (fem-biaxial: its first row and its end), and the two side files
    assert writes >= (4 if name == "fem-biaxial" else 3)
    before = state(tmp_path)
    assert sorted(before) == sorted(["r.h5"] + ["r" + s for s in SIDES[name]])
    for n in range(1, writes + 1):
        r, _ = _in_process(cli, monkeypatch, [*args, "--overwrite", "-q"], n)
        assert r.exit_code == 1, (n, r.output)
        line = one_line(r.output)
        assert line.startswith("run failed: ") and "no space left on its disk" in line, n
        assert "the unfinished replacement is removed" in line, line
        assert_nothing_lost(tmp_path, before, line, out)


def test_a_batch_whose_hdf5_meets_the_full_disk_loses_nothing(cli, tmp_path, smoke_files,
                                                               monkeypatch):
    """The disk fills between the free-space check and HDF5's write of an item (h5py says
    so with a RuntimeError naming errno 28): exit 1, one line, the replacement removed."""
    out = tmp_path / "r.h5"
    args = command("generate-revs", out, smoke_files)
    assert cli(*args, "-q").exit_code == 0
    before = state(tmp_path)
    flushes = [0]
    flush = h5py.File.flush

    def failing(self):
        flushes[0] += 1
        if flushes[0] == 3:
            raise RuntimeError("Can't write data (file write failed: errno = 28, error message"
                               " = 'No space left on device')")
        return flush(self)

    monkeypatch.setattr(h5py.File, "flush", failing)
    try:
        r = cli(*args, "--overwrite", "-q")
    finally:
        monkeypatch.undo()
        disk.HDF5_BROKEN.clear()
    assert r.exit_code == 1, r.output
    line = one_line(r.output)
    assert line.startswith(f"run failed: {out}.part: no space left on its disk")
    assert "the unfinished replacement is removed" in line
    assert_nothing_lost(tmp_path, before, line, out)
