"""Output hazards: every destination is checked before work starts, a file another live run is
writing is refused naming that run, a stale lock is recognised, and replacing is all or nothing.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import pytest

from femdem_cli.io.locks import OutputLock, holder, lock_path
from tests.faults.conftest import GEN, SMOKE, sets
from tests.faults.helpers import femdem, here, one_line, read_until, run


def gen(cli, out, *extra):
    return cli("generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN[:1] + GEN[1:]),
               "--set", "count=2", *extra)


def test_out_is_an_existing_folder(cli, tmp_path):
    r = gen(cli, tmp_path)
    assert r.exit_code == 2
    assert one_line(r.output) == (f"error: {tmp_path}: is a folder; name a file, or end the path "
                                  "with / to write the default file name inside it")


def test_trailing_slash_means_a_folder(cli, tmp_path):
    r = gen(cli, f"{tmp_path / 'new'}/", "-q")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "new" / "revs.h5").is_file()
    assert not (tmp_path / "new.h5").exists()


def test_out_under_a_file(cli, tmp_path):
    (tmp_path / "f").write_text("x")
    r = gen(cli, tmp_path / "f" / "r.h5")
    assert r.exit_code == 2 and one_line(r.output).endswith(f"{tmp_path / 'f'} is a file, not a folder")


def test_select_onto_its_own_input_is_refused(cli, tmp_path, smoke_files):
    revs = tmp_path / "revs.h5"
    shutil.copy(smoke_files[0], revs)
    before = revs.read_bytes()
    r = cli("select", revs, "--out", revs, "--overwrite")
    assert r.exit_code == 2 and "is also an input" in one_line(r.output)
    assert revs.read_bytes() == before
    # the same file under another name (a symbolic link) is the same input
    (tmp_path / "alias.h5").symlink_to(revs)
    r = cli("select", revs, "--out", tmp_path / "alias.h5", "--overwrite")
    assert r.exit_code == 2 and "is also an input" in r.output


def test_dem_biaxial_onto_its_input_is_refused(cli, tmp_path, smoke_files):
    sel = tmp_path / "sel.h5"
    shutil.copy(smoke_files[1], sel)
    r = cli("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", sel, "--out", sel, "--overwrite")
    assert r.exit_code == 2 and "is also an input" in one_line(r.output)


def test_select_replaces_file_and_tables_together(cli, tmp_path, smoke_files):
    out = tmp_path / "sel.h5"
    r = cli("select", smoke_files[0], "--out", out)
    assert r.exit_code == 0, r.output
    md = tmp_path / "sel.table3.md"
    stamp = {p: p.stat().st_mtime_ns for p in (out, md, tmp_path / "sel.table3.csv")}
    # refused without --overwrite: the file and its tables stay as they are
    r = cli("select", smoke_files[0], "--out", out)
    assert r.exit_code == 2
    assert {p: p.stat().st_mtime_ns for p in stamp} == stamp
    r = cli("select", smoke_files[0], "--out", out, "--overwrite")
    assert r.exit_code == 0, r.output
    assert all(p.stat().st_mtime_ns != t for p, t in stamp.items())
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob("*.lock"))


def test_select_and_plot_refuse_an_unfinished_population(cli, tmp_path, smoke_files):
    revs = tmp_path / "revs.h5"
    shutil.copy(smoke_files[0], revs)
    with h5py.File(revs, "a") as f:
        f.attrs["status"] = "running"
        del f["summary"]  # as a killed run leaves it: the summary is written last
    r = cli("select", revs, "--out", tmp_path / "s.h5")
    assert r.exit_code == 2 and "unfinished (status running)" in one_line(r.output)
    r = cli("plot", revs, "--out", tmp_path / "figs")
    assert r.exit_code == 2 and "unfinished (status running)" in one_line(r.output)
    assert "--resume" in r.output


def test_a_file_being_written_is_refused_naming_the_run(cli, tmp_path):
    out = tmp_path / "revs.h5"
    with OutputLock.acquire(out):  # this process stands for the other run
        r = gen(cli, out, "--overwrite")
        line = one_line(r.output)
        assert r.exit_code == 2
        assert f"is being written by run PID {os.getpid()}" in line
        assert holder(out)["pid"] == os.getpid()
    assert holder(out) is None and not lock_path(out).exists()


def test_a_stale_lock_of_a_dead_run_is_reused(cli, tmp_path):
    out = tmp_path / "revs.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    lock_path(out).write_text(json.dumps({"pid": int(dead), "host": "x", "command": "old"}))
    assert holder(out) is None  # nobody holds its flock: stale
    r = gen(cli, out, "-q")
    assert r.exit_code == 0, r.output
    assert not lock_path(out).exists()


def test_two_writers_on_one_file(tmp_path):
    """A second run aimed at a file that a live run is writing is refused, with --overwrite too,
    and the first run's file is complete and valid at its end."""
    out = tmp_path / "revs.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN)]
    first = femdem(*args)
    read_until(first, "rev ", 1)
    second = here(*args, "--overwrite")
    assert second.returncode == 2
    assert f"is being written by run PID {first.pid}" in one_line(second.stderr)
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed" and len(f["revs"]) == 6


def test_reading_a_file_being_written_names_the_run(tmp_path):
    out = tmp_path / "revs.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN)]
    first = femdem(*args)
    try:
        read_until(first, "rev ", 1)
        r = here("select", out, "--out", tmp_path / "s.h5")
        assert r.returncode == 2
        line = one_line(r.stderr)
        assert f"run PID {first.pid}" in line or "unfinished (status running)" in line
    finally:
        first.send_signal(signal.SIGKILL)
        first.communicate(timeout=60)


DROP = ["setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner"]


def unprivileged(*args) -> subprocess.CompletedProcess:
    """femdem ARGS as root without the capabilities that bypass file permissions."""
    if shutil.which("setpriv") is None:
        pytest.skip("setpriv (util-linux) is needed to drop root's file capabilities")
    from tests.faults.helpers import ROOT, env

    return subprocess.run([*DROP, sys.executable, "-m", "femdem_cli.cli", *map(str, args)],
                          capture_output=True, text=True, env=env(), cwd=ROOT, timeout=120)


def test_read_only_folder_is_refused_before_any_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        t0 = time.monotonic()
        r = unprivileged("generate-revs", SMOKE / "revs.yaml", "--out", ro / "r.h5", *sets(GEN))
        assert r.returncode == 2, r.stderr
        assert one_line(r.stderr) == f"error: {ro / 'r.h5'}: cannot write in {ro} (permission denied)"
        assert time.monotonic() - t0 < 30 and not list(ro.iterdir())
    finally:
        ro.chmod(0o755)


def test_unreadable_input_exits_2(tmp_path, smoke_files):
    revs = tmp_path / "revs.h5"
    shutil.copy(smoke_files[0], revs)
    revs.chmod(0o000)
    for args in (["select", revs], ["plot", revs],
                 ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", revs]):
        r = unprivileged(*args, "--out", tmp_path / "o.h5")
        assert r.returncode == 2, r.stderr
        line = one_line(r.stderr)
        assert str(revs) in line and ("not readable" in line or "permission denied" in line)


def test_resuming_a_damaged_file_says_to_start_again(cli, tmp_path, reference_revs):
    out = tmp_path / "revs.h5"
    data = reference_revs.read_bytes()
    out.write_bytes(data[: len(data) // 2])
    r = gen(cli, out, "--resume")
    assert r.exit_code == 2
    line = one_line(r.output)
    assert line.startswith(f"error: {out}: not a readable HDF5 file") and "--overwrite" in line
    assert out.read_bytes() == data[: len(data) // 2]  # left as it was, for the user to judge


def test_resuming_with_another_config_is_refused(cli, tmp_path):
    out = tmp_path / "revs.h5"
    assert gen(cli, out, "-q").exit_code == 0
    r = gen(cli, out, "--resume", "--set", "seed=99")
    assert r.exit_code == 2 and "different config" in one_line(r.output)
    # the key that differs, with both values (issue 29 item 5: it named none)
    assert "different config: seed (7 in the file, 99 now);" in one_line(r.output)
    # another executor is the same experiment: an already complete file is left as it is
    before = out.read_bytes()
    r = gen(cli, out, "--resume", "--set", "executor.kind=threads", "-j", "2")
    assert r.exit_code == 0, r.output
    assert out.read_bytes() == before


@pytest.fixture
def small_disk(tmp_path):
    """A 4.05 MiB filesystem (tmpfs; needs the right to mount, else the test is skipped)."""
    d = tmp_path / "small"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4150k", "tmpfs", str(d)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {r.stderr.strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


def test_a_full_disk_stops_the_run_cleanly_and_resume_continues(small_disk, tmp_path):
    out = small_disk / "r.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN), "--set", "count=8",
            "--set", "n_particles=40"]
    r = run(*args, "-q")
    assert r.returncode == 1
    line = one_line(r.stderr)
    assert line.startswith(f"run failed: {out}:") and "MiB left on its disk" in line
    with h5py.File(out, "r") as f:  # every finished REV kept, readable, and it says why
        assert f.attrs["status"] == "error" and "left on its disk" in f.attrs["status_cause"]
        kept = len(f["revs"])
    assert 1 <= kept < 8
    # room again (the file moves to a bigger disk): --resume continues from the kept REVs
    big = tmp_path / "r.h5"
    shutil.copy(out, big)
    r = here(*args[:3], big, *args[4:], "--resume", "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(big, "r") as f:
        assert f.attrs["status"] == "completed" and len(f["revs"]) == 8


def test_a_lock_its_owner_never_released_goes_with_the_process(tmp_path):
    """A signal between taking a lock and the caller's try (seen: SIGTERM 0.67 s into a
    fem-biaxial run left NAME.lock) leaves a lock nobody releases: the CLI releases every lock
    the process still holds on its way out (io/locks.release_all, from cli.main)."""
    from femdem_cli.io import locks

    out = tmp_path / "r.h5"
    locks.OutputLock.acquire(out)                  # its owner is gone before its release
    assert locks.lock_path(out).exists()
    locks.release_all()
    assert not locks.lock_path(out).exists()
    locks.OutputLock.acquire(out).release()        # and the result can be written again
