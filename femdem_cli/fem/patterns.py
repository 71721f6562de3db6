"""REV patterns: one label (a string) per element, paper Fig. 8 and 12.

Labels are kept as strings. ``strong``/``weak`` are placeholders that :func:`resolve_labels`
maps to REV labels (e.g. from a dem_biaxial.h5 ranking) once that is known; the FE never
interprets them. Element e = iy·nx + ix, iy = 0 the bottom row.

* ``homogeneous``: labels[0] everywhere.
* ``checkerboard``: labels[0] where ix + iy is even (the bottom-left element), labels[1] elsewhere.
* ``random``: exactly round(weak_fraction · ne) elements get labels[1] (weak), drawn without
  replacement by ``numpy.random.default_rng(seed)``; the rest labels[0].
* ``draw``: each element's REV drawn from a set of k ≥ 2 labels (e.g. 12 of the 24 REVs of a
  revs.h5, the paper's "more REVs"), balanced — every label on ⌊ne/k⌋ or ⌈ne/k⌉ elements, the
  first ne mod k labels once more — and placed by a permutation of
  ``numpy.random.default_rng(seed)``. Balanced rather than independent draws, so that a run
  holds every REV of the set and no REV dominates by chance (50 independent draws of 12 labels
  leave one out with probability 0.15).
* ``imperfection``: labels[1] at element (ix, iy), labels[0] elsewhere.
* ``map``: an explicit ny × nx array of labels, rows written **top row first** (as the
  specimen is drawn), columns left to right.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

PATTERN_KINDS = ("homogeneous", "checkerboard", "random", "draw", "imperfection", "map")


def homogeneous(nx: int, ny: int, label: str) -> np.ndarray:
    return np.full(nx * ny, label, dtype=object)


def checkerboard(nx: int, ny: int, first: str, second: str) -> np.ndarray:
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
    return np.where(((ix + iy) % 2 == 0).ravel(), first, second).astype(object)


def random_pattern(nx: int, ny: int, strong: str, weak: str, weak_fraction: float,
                   seed: int) -> np.ndarray:
    ne = nx * ny
    n_weak = int(round(weak_fraction * ne))
    out = np.full(ne, strong, dtype=object)
    out[np.random.default_rng(seed).choice(ne, size=n_weak, replace=False)] = weak
    return out


def draw(nx: int, ny: int, labels: Sequence[str], seed: int) -> np.ndarray:
    ne = nx * ny
    out = np.array([labels[e % len(labels)] for e in range(ne)], dtype=object)
    return out[np.random.default_rng(seed).permutation(ne)]


def imperfection(nx: int, ny: int, strong: str, weak: str, element: Sequence[int]) -> np.ndarray:
    ix, iy = int(element[0]), int(element[1])
    if not (0 <= ix < nx and 0 <= iy < ny):
        raise ValueError(f"element ({ix}, {iy}) is outside the {nx} x {ny} mesh")
    out = np.full(nx * ny, strong, dtype=object)
    out[iy * nx + ix] = weak
    return out


def from_map(nx: int, ny: int, rows: Sequence[Sequence[str]]) -> np.ndarray:
    arr = np.array([[str(v) for v in r] for r in rows], dtype=object)
    if arr.shape != (ny, nx):
        raise ValueError(f"map has shape {arr.shape}, expected (ny, nx) = ({ny}, {nx})")
    return arr[::-1].ravel()                        # top-first rows -> iy = 0 first


def build_pattern(kind: str, nx: int, ny: int, labels: Sequence[str] | None = None,
                  weak_fraction: float | None = None, seed: int | None = None,
                  element: Sequence[int] | None = None,
                  rows: Sequence[Sequence[str]] | None = None) -> np.ndarray:
    """Element labels (ne,) of dtype object (str) for a pattern kind."""
    labels = list(labels or [])
    if kind == "homogeneous":
        return homogeneous(nx, ny, labels[0])
    if kind == "checkerboard":
        return checkerboard(nx, ny, labels[0], labels[1])
    if kind == "random":
        return random_pattern(nx, ny, labels[0], labels[1], float(weak_fraction), int(seed))
    if kind == "draw":
        return draw(nx, ny, labels, int(seed))
    if kind == "imperfection":
        return imperfection(nx, ny, labels[0], labels[1], element)
    if kind == "map":
        return from_map(nx, ny, rows)
    raise ValueError(f"unknown pattern kind {kind!r}; expected one of {PATTERN_KINDS}")


def resolve_labels(labels: np.ndarray, mapping: Mapping[str, str]) -> np.ndarray:
    """Replace placeholder labels (e.g. ``strong``/``weak``) by their mapped REV labels."""
    return np.array([mapping.get(s, s) for s in labels], dtype=object)


def needs_resolution(labels: np.ndarray) -> bool:
    return bool(np.isin(labels, ["strong", "weak"]).any())
