"""The paper's six REV labels (Table III) and their order, which tables and legends keep."""

from __future__ import annotations

LABELS = ("PF-A", "PF-B", "CN-A", "CN-B", "RS-A", "RS-B")


def ordered(names) -> list[str]:
    """The paper's label order first, anything else after, alphabetically."""
    names = list(names)
    known = [lab for lab in LABELS if lab in names]
    return known + sorted(n for n in names if n not in known)
