"""Exceptions that the CLI turns into exit codes.

`InputError` (exit 2) is bad usage, a bad config or a bad input file; its message is one line
that names the file (and line and key where there is one). `RunFailed` (exit 1) is a run that
stopped early; the result file it leaves is valid and records why.
"""


class InputError(Exception):
    """Bad config, bad input file or bad usage: exit code 2."""


class RunFailed(Exception):
    """A run stopped early with a recorded status: exit code 1."""
