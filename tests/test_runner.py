"""run_batch with a trivial item function: written as items finish, resumed, failures kept."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from femdem_cli.config.base import StrictModel
from femdem_cli.config.common import ExecutorConfig
from femdem_cli.errors import Interrupted, RunFailed
from femdem_cli.experiments.runner import BatchRun, run_batch, starmap
from femdem_cli.progress import Reporter
from tests.faults.helpers import assert_same_file

NAMES = [f"{k:03d}" for k in range(5)]


class Cfg(StrictModel):
    n: int = 5
    bad: int = -1          # the item that fails (none when -1)
    executor: ExecutorConfig = ExecutorConfig(kind="serial")


class Log(Reporter):
    def __init__(self):
        super().__init__(tty=False)
        self.lines: list[str] = []

    def log(self, msg: str) -> None:
        self.lines.append(msg)


def square(task: tuple[int, int]) -> dict:
    k, bad = task
    return {"k": k, "error": f"item {k} is bad"} if k == bad else {"k": k, "value": k * k}


def write(f, name: str, r: dict) -> None:
    if "error" in r:
        f["failures"].require_group(name).attrs["error"] = r["error"]
    else:
        f["items"].create_dataset(name, data=np.array([r["value"]]))


def summarise(f) -> dict:
    values = {n: int(f["items"][n][0]) for n in f["items"]}
    f.attrs["total"] = sum(values.values())
    f.attrs["status"] = "completed" if not len(f["failures"]) else "partial"
    f.attrs["status_cause"] = ""  # the interrupted run had set one
    return {"values": values, "failed": sorted(f["failures"])}


def spec(cfg: Cfg, **kw) -> BatchRun:
    base = dict(kind="revs", cfg=cfg, groups=("items", "failures"),
                items={f"{k:03d}": (k, cfg.bad) for k in range(cfg.n)}, work=square,
                write=write, summarise=summarise, executor=cfg.executor, title="squares",
                attrs={"source": "test"},
                failure=lambda f, s: f"{len(s['failed'])} failed: {s['failed']}" if s["failed"] else None)
    return BatchRun(**{**base, **kw})


def stored(path) -> dict:
    with h5py.File(path, "r") as f:
        return {"status": str(f.attrs["status"]), "items": sorted(f["items"]),
                "failures": {n: str(f["failures"][n].attrs["error"]) for n in f["failures"]}}


def test_items_are_written_as_they_finish_and_a_resume_skips_them(tmp_path):
    cfg = Cfg()
    whole = run_batch(spec(cfg), tmp_path / "whole.h5")
    assert whole["values"] == {n: k * k for k, n in enumerate(NAMES)}

    out, calls = tmp_path / "cut.h5", []

    def stop_at_2(task):  # a Ctrl-C while item 2 runs: 0 and 1 are already in the file
        calls.append(task[0])
        if task[0] == 2:
            raise KeyboardInterrupt
        return square(task)

    with pytest.raises(Interrupted, match="keeps 2 finished item"):
        run_batch(spec(cfg, work=stop_at_2), out)
    assert stored(out) == {"status": "interrupted", "items": NAMES[:2], "failures": {}}

    calls.clear()
    log = Log()
    threads = cfg.model_copy(update={"executor": ExecutorConfig(kind="threads", workers=2)})
    res = run_batch(spec(threads, work=lambda t: (calls.append(t[0]), square(t))[1]), out,
                    resume=True, reporter=log)
    assert sorted(calls) == [2, 3, 4]                  # finished items are not run again
    assert f"resuming {out}: 2 of 5 items done" in log.lines
    assert res == whole
    assert_same_file(out, tmp_path / "whole.h5")       # the same file as an uninterrupted run

    calls.clear()                                      # complete: summarised, nothing run
    assert run_batch(spec(cfg, work=lambda t: calls.append(t) or square(t)), out,
                     resume=True) == whole and calls == []


def test_a_failed_item_is_recorded_and_fails_the_run_with_the_file_in_place(tmp_path):
    out = tmp_path / "bad.h5"
    with pytest.raises(RunFailed, match=r"1 failed: \['003'\]"):
        run_batch(spec(Cfg(bad=3)), out)
    assert stored(out) == {"status": "partial", "items": ["000", "001", "002", "004"],
                           "failures": {"003": "item 3 is bad"}}
    with h5py.File(out, "r") as f:
        assert f.attrs["total"] == 0 + 1 + 4 + 16 and f.attrs["source"] == "test"
    assert not out.with_name("bad.h5.lock").exists()   # committed and released before raising


@pytest.mark.parametrize("kind,workers", [("serial", 1), ("threads", 2), ("process", 2)])
def test_starmap_reduces_every_result_under_its_name(kind, workers):
    """The map: every task run once on the backend, each result handed to the reduce with its
    own name (in finishing order, which a pool may shuffle)."""
    tasks = {f"n{k}": (k, -1) for k in range(5)}
    got: dict = {}
    starmap(square, tasks, ExecutorConfig(kind=kind, workers=workers),
            lambda name, r: got.__setitem__(name, got.get(name, []) + [r["value"]]))
    assert got == {f"n{k}": [k * k] for k in range(5)}
