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
    e["FEMDEM_NO_TTY"] = "1"
    e.pop("FEMDEM_WORKERS", None)
    return e


def femdem(*args, **kw) -> subprocess.Popen:
    """Start ``femdem ARGS`` as a child process (own session, so signals reach it alone)."""
    return subprocess.Popen([sys.executable, "-m", "femdem_cli.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env(), cwd=kw.pop("cwd", ROOT), start_new_session=True, **kw)


def run(*args, timeout: float = 300, **kw) -> subprocess.CompletedProcess:
    p = femdem(*args, **kw)
    out, err = p.communicate(timeout=timeout)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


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
