"""Exceptions that the CLI turns into exit codes.

`InputError` (exit 2) is bad usage, a bad config or a bad input file; its message is one line
that names the file (and line and key where there is one). `RunFailed` (exit 1) is a run that
stopped early; the result file it leaves is valid and records why. `Interrupted` (exit 130 for
SIGINT, 143 for SIGTERM) is a run stopped by a signal: what finished is in the file, whose
status says ``interrupted``, and ``--resume`` continues it. Anything else is a bug: exit 3.
"""

import signal


class InputError(Exception):
    """Bad config, bad input file or bad usage: exit code 2."""


class RunFailed(Exception):
    """A run stopped early with a recorded status: exit code 1."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so every runner stops the same way."""


class Interrupted(Exception):
    """A run stopped by SIGINT or SIGTERM after recording what finished: exit 128 + signal."""

    def __init__(self, message: str, signum: int = signal.SIGINT):
        super().__init__(message)
        self.signum = int(signum)

    @classmethod
    def of(cls, exc: BaseException, message: str) -> "Interrupted":
        return cls(message, signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
