"""What the fault tests share: running the CLI in a child process and looking at processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def env() -> dict:
    e = dict(os.environ)
    e.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    e.pop("FEMDEM_WORKERS", None)
    return e


def _default_sigint() -> None:
    # a shell's background job inherits SIGINT ignored, and Python then installs no Ctrl-C
    # handler: the child would run on through the SIGINT the test sends
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def femdem(*args, **kw) -> subprocess.Popen:
    """Start ``femdem ARGS`` as a child process (own session, so signals reach it alone; SIGINT
    at its default, whatever this process inherited)."""
    return subprocess.Popen([sys.executable, "-m", "femdem_cli.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env(), cwd=kw.pop("cwd", ROOT), start_new_session=True,
                            preexec_fn=_default_sigint, **kw)


def run(*args, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    p = femdem(*args, **kw)
    out, err = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def here(*args) -> subprocess.CompletedProcess:
    """``femdem ARGS`` run in this process, returned as :func:`run` returns a child's: for the
    runs whose process is not the subject (a resume after a kill, a second writer), sparing a
    child's start-up (its imports and numba cache loads, about 2 s)."""
    from typer.testing import CliRunner

    import femdem_cli.cli  # noqa: F401  (registers every subcommand)
    from femdem_cli.commands.common import app

    r = CliRunner(env={"FEMDEM_WORKERS": None}).invoke(app, [str(a) for a in args])
    return subprocess.CompletedProcess(["femdem", *map(str, args)], r.exit_code, r.stdout,
                                       r.stderr)


def children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc)."""
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        kids.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_until(cond, timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(period)
    return cond()


def kill(p: subprocess.Popen, sig=signal.SIGKILL) -> None:
    os.kill(p.pid, sig)
    p.communicate(timeout=60)


# Attributes that differ between any two runs of the same thing: the command line, and the
# commit (a reference made at the start of a session may predate a commit made meanwhile).
VOLATILE = ("command_line", "git_commit")


def _config_sans_executor(text) -> bytes:
    # where the work ran (executor kind and workers) never changes a number
    import yaml

    d = yaml.safe_load(text)
    d.pop("executor", None)
    return yaml.safe_dump(d).encode()


def dump(path) -> dict:
    """Every dataset's bytes and every attribute of an HDF5 file, by full name."""
    import h5py
    import numpy as np

    out: dict = {}

    def attrs(name, obj):
        for k, v in obj.attrs.items():
            if k in VOLATILE or "wall_time" in k:
                continue
            if name == "/" and k == "config":
                out["/@config"] = _config_sans_executor(v)
                continue
            v = np.asarray(v)
            out[f"{name}@{k}"] = (v.dtype.str, v.shape, v.tobytes())

    with h5py.File(path, "r") as f:
        attrs("/", f)

        def visit(name, obj):
            attrs(name, obj)
            if isinstance(obj, h5py.Dataset):
                a = obj[()]
                a = np.asarray(a)
                out[name] = (a.dtype.str, a.shape, a.tobytes())

        f.visititems(visit)
    return out


def assert_same_file(a, b) -> None:
    da, db = dump(a), dump(b)
    assert sorted(da) == sorted(db), set(da) ^ set(db)
    diff = [k for k in da if da[k] != db[k]]
    assert not diff, diff


def read_until(p: subprocess.Popen, marker: str, count: int, timeout: float = 120) -> list[str]:
    """Read the child's stderr lines until ``count`` of them contain ``marker``.

    Byte by byte from the pipe itself, never through ``p.stderr``'s buffer: a buffered
    ``readline`` takes every line that has arrived, and ``select`` on the pipe then waits for
    more output while the marker's line sits read in the buffer (a kill meant for run k came
    after the last run when two lines arrived together). What follows the marker stays in the
    pipe for whoever reads it next."""
    import os
    import selectors

    fd = p.stderr.fileno()
    seen, lines, line = 0, [], bytearray()
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    end = time.monotonic() + timeout
    while seen < count:
        if time.monotonic() > end or not sel.select(timeout=max(0.0, end - time.monotonic())):
            raise AssertionError(f"no {count} x {marker!r} within {timeout} s: {lines}")
        byte = os.read(fd, 1)
        if not byte:
            raise AssertionError(f"child ended before {count} x {marker!r}: {lines}")
        line += byte
        if byte == b"\n":
            lines.append(line.decode(errors="replace"))
            seen += marker in lines[-1]
            line = bytearray()
    return lines


def numba_threads(_=None) -> int:
    """Run in a pool worker: how many threads numba would use there."""
    import numba

    return numba.get_num_threads()


def one_line(text: str) -> str:
    """The one non-blank line of a command's stderr (or output), which holds no traceback."""
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text, text
    return lines[0]
