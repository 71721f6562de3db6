"""Which REVs a result was computed from, so that results are compared only when their REVs are
the same ones.

A label names an REV only within its population: every ``select`` names six REVs PF-A ... RS-B,
so two populations share every label, and a FEM×DEM run of one population's CN-A drawn against
the pure DEM test of another's would look like a comparison of one REV. Each run records the
SHA-256 of the REV file it read (root attribute ``input_sha256``, role ``revs``:
``io/inputs.py``); two results are paired (:meth:`Pairing.same`) only when they record the same
one. A result that records none (written before inputs were recorded) pairs only with another
that records none: nothing says whether its REVs are the others'. A refused pairing is a
warning naming both files, once per pair of files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from femdem_cli.io.h5 import open_result
from femdem_cli.io.inputs import stored

ROLE = "revs"


def recorded(attrs) -> str | None:
    """The content hash of the REV file a result read (its root attributes), None when unknown."""
    found = stored(attrs)
    digest = (found or {}).get(ROLE)
    return str(digest) if digest else None


def of_file(path: Path, kind: str) -> str | None:
    """:func:`recorded` of a result file of ``kind``."""
    with open_result(path, kind) as f:
        return recorded(f.attrs)


@dataclass
class DemFile:
    """A dem_biaxial input: its distinct name, its tests (``io.dem_biaxial_file.read_runs``)
    and the REV file they tested."""
    stem: str
    path: Path
    runs: list
    revs: str | None

    @property
    def source(self) -> tuple[Path, str | None]:
        return self.path, self.revs


def _short(digest: str | None) -> str:
    return digest[:12] if digest else "none recorded"


class Pairing:
    """Judges pairings of results by their REV files; ``warn`` is told each refused pair of
    files once."""

    def __init__(self, warn: Callable[[str], None] | None = None):
        self.warn = warn or (lambda msg: None)
        self._told: set[frozenset] = set()

    def same(self, a: tuple[Path | None, str | None], b: tuple[Path | None, str | None],
             what: str = "") -> bool:
        """Whether results ``a`` and ``b`` ((path, :func:`recorded`) each) share their REVs;
        warns when they do not (``what``: the pairing, for the message)."""
        if a[1] == b[1]:
            return True
        key = frozenset((str(a[0]), str(b[0])))
        if key not in self._told:
            self._told.add(key)
            self.warn(f"{a[0]} and {b[0]} were computed from different REV files (revs "
                      f"content hash {_short(a[1])} and {_short(b[1])}): not compared"
                      + (f" ({what})" if what else "") + "; the REVs that share a label "
                      "there are other REVs")
        return False

    def tests(self, source: tuple[Path | None, str | None], dem: Iterable[DemFile],
              labels: Iterable[str], what: str = "") -> list[tuple[str, dict]]:
        """(stem, test) of each pure DEM test of one of ``labels`` among ``dem`` whose REVs
        are those of the result ``source``; a file of other REVs that holds such a label is
        warned about (files that share no label were never a pair)."""
        labels = set(labels)
        out = []
        for f in dem:
            mine = [d for d in f.runs if d["label"] in labels]
            if mine and self.same(source, f.source, what):
                out += [(f.stem, d) for d in mine]
        return out
