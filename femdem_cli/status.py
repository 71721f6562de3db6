"""The statuses of every result file and of every run or test inside one: one vocabulary.

A file's root ``status`` attribute, a DEM test's ``status`` in a dem_biaxial.h5 and a run's
record in a sweep.h5 are all spelled from :class:`Status`. Writers write the member (its value
is the string stored); readers go through :func:`of`, which also reads the spellings of files
written before this vocabulary (``done``, ``ok``: success), so old results still load.

``status_cause`` (or a test's ``cause``) says why, in words, for every status but ``completed``.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """A status; ``Status.X.meaning`` says what it means, in one line."""

    def __new__(cls, value: str, meaning: str):
        obj = str.__new__(cls, value)
        obj._value_ = value
        obj.meaning = meaning
        return obj

    RUNNING = ("running", "being written, or its writer was killed: --resume continues it")
    COMPLETED = ("completed", "finished: every item, step or test asked for is there")
    PARTIAL = ("partial", "finished, but some items failed (/failures and status_cause say "
               "which and why)")
    FAILED = ("failed", "finished without a usable result: a DEM test its kernel stopped "
              "before it had a curve, or a sweep whose reference run has none")
    MIN_STEP_REACHED = ("min_step_reached", "an FE run whose Newton solver did not converge "
                        "at the minimum load step: the converged steps are kept")
    UNSTABLE = ("unstable", "an explicit-scheme run whose stability guard tripped: the steps "
                "before it are kept")
    BUDGET_REACHED = ("budget_reached", "an explicit-scheme run stopped at its "
                      "fem.explicit.max_macro_steps: the rows of its last checkpoint are kept, "
                      "--resume with a larger budget continues it")
    INTERRUPTED = ("interrupted", "stopped by SIGINT / SIGTERM: what finished is kept, "
                   "--resume continues it")
    ERROR = ("error", "stopped by an exception (its type and message in status_cause)")


# spellings of success in files written before this module: still read as completed
LEGACY = {"done": Status.COMPLETED, "ok": Status.COMPLETED}

# a file in one of these still has work to do: a resume continues it, a reader refuses it
UNFINISHED = frozenset({Status.RUNNING, Status.INTERRUPTED, Status.ERROR})


def of(value) -> Status | None:
    """The status a stored value (str or bytes) spells, old spellings included; None for a
    missing (empty) one. Raises ValueError for a word that is no status."""
    text = value.decode() if isinstance(value, bytes) else str(value)
    if text == "":
        return None
    if text in LEGACY:
        return LEGACY[text]
    return Status(text)


def spelled(value) -> str:
    """A stored status in today's spelling (``done``, ``ok`` -> ``completed``); a word that is
    no status (a foreign or damaged file) as it is, for a reader to show, not to crash on."""
    try:
        s = of(value)
    except ValueError:
        return value.decode() if isinstance(value, bytes) else str(value)
    return "" if s is None else s.value


def read(attrs, key: str = "status") -> Status | None:
    """The status in an HDF5 attribute set (None when absent or empty)."""
    return of(attrs.get(key, ""))


def is_completed(value) -> bool:
    """Whether a stored status (any spelling) is success."""
    try:
        return of(value) is Status.COMPLETED
    except ValueError:
        return False


def is_unfinished(value) -> bool:
    """Whether a stored status says its file still has work to do."""
    try:
        return of(value) in UNFINISHED
    except ValueError:
        return False


def write(attrs, status: Status | str, cause: str | None = None, key: str = "status") -> None:
    """Store ``status`` (checked to be one of :class:`Status`) and, where given, its cause
    (``status_cause``) in HDF5 attributes. h5py stores a plain ``str`` only (a ``Status`` is a
    ``str`` subclass it refuses), so a writer passes its status here or writes ``.value``."""
    attrs[key] = Status(status).value
    if cause is not None:
        attrs["status_cause"] = cause
