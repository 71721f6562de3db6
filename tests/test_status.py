"""One status vocabulary (femdem_cli.status): what readers accept, what writers store."""

from __future__ import annotations

import h5py
import pytest

from femdem_cli.status import (LEGACY, UNFINISHED, Status, is_completed, is_unfinished, of,
                               spelled, write)


def test_every_status_reads_back_as_itself_and_old_spellings_of_success_as_completed():
    for s in Status:
        assert of(s.value) is s and of(s.value.encode()) is s
        assert s.meaning and "\n" not in s.meaning           # one line each
    assert LEGACY == {"done": Status.COMPLETED, "ok": Status.COMPLETED}
    assert is_completed(b"done") and is_completed("ok") and is_completed("completed")
    assert not is_completed("partial") and not is_completed("") and not is_completed("what")
    assert of("") is None
    with pytest.raises(ValueError):
        of("diverged")                                       # no status of femdem
    # what readers show: today's spelling, and a foreign word as it is (never a crash)
    assert [spelled(x) for x in (b"ok", "done", "partial", "", "diverged")] == [
        "completed", "completed", "partial", "", "diverged"]


def test_unfinished_is_what_a_resume_continues():
    assert {s for s in Status if is_unfinished(s.value)} == set(UNFINISHED) == {
        Status.RUNNING, Status.INTERRUPTED, Status.ERROR}
    assert not is_unfinished("done")  # an old finished file is finished


def test_write_stores_a_plain_string_h5py_accepts_and_refuses_a_non_status(tmp_path):
    with h5py.File(tmp_path / "a.h5", "w") as f:
        with pytest.raises(TypeError):  # why writers go through write() / .value
            f.attrs["x"] = Status.COMPLETED
        write(f.attrs, Status.MIN_STEP_REACHED, "why")
        write(f.attrs, "completed", key="other")
        with pytest.raises(ValueError):
            write(f.attrs, "ok")                             # old spellings are read, not written
    with h5py.File(tmp_path / "a.h5", "r") as f:
        assert (f.attrs["status"], f.attrs["status_cause"], f.attrs["other"]) == (
            "min_step_reached", "why", "completed")


def test_the_failure_map_colours_only_statuses_a_run_can_end_with():
    from femdem_cli.plots.sweep import STATUS_COLOURS, WRONG_CATEGORY

    statuses = set(STATUS_COLOURS) - {"finished", WRONG_CATEGORY}
    assert statuses <= {s.value for s in Status}              # nothing unwritten ("diverged")
    # every way a run can end short of success has its own colour
    assert statuses == {s.value for s in Status} - {"completed", "running", "partial"}
