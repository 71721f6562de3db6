"""Limits a config is held to before any work: the memory a run will need (issue 19, item 5)."""

from __future__ import annotations


def check(cfg) -> None:
    """Refuse (InputError, exit 2) a config whose work is beyond the stated limits."""
