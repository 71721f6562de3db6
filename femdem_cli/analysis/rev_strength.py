"""The pure DEM strength of the REVs a shear band passes through, against the specimen's.

**Band REV strength**: with the pure DEM tests of a run's REVs (dem_biaxial runs of its REV
file, matched by label: :mod:`.rev_source`), the mean DEM peak q/σ0 of the REVs of the band's
Gauss points (the top decile of ε_d, :func:`.bands.band_points`) against that mean over all
Gauss points: a band that seeks the weaker REVs has the lower mean; the two agree when the REVs
play no part. **Chance**: the share of :data:`DRAWS` random sets of as many elements as the
band touches (fixed seed) whose mean DEM peak is as low or lower — a band placed blind to the
REVs is that weak that often; elements, not Gauss points, since an element's four points share
one REV.
"""

from __future__ import annotations

import numpy as np

from femdem_cli.analysis import bands
from femdem_cli.analysis.runs import FemRun

DRAWS = 4000


def dem_tests(found: list[tuple[str, dict]]) -> dict[str, dict]:
    """{label: pure DEM test}, the first test of each label with a finite q/σ0 among ``found``
    ((stem, test) of the dem_biaxial inputs of the run's REVs: ``rev_source.Pairing.tests``)."""
    tests: dict[str, dict] = {}
    for _, d in found:
        if d["label"] not in tests and np.isfinite(np.asarray(d["q_over_p"], float)).any():
            tests[d["label"]] = d
    return tests


def dem_peaks(tests: dict[str, dict]) -> dict[str, float]:
    """{label: pure DEM peak q/σ0} of :func:`dem_tests`."""
    return {lab: float(np.nanmax(np.asarray(d["q_over_p"], float))) for lab, d in tests.items()}


def point_peaks(run: FemRun, peaks: dict[str, float]) -> np.ndarray | None:
    """(ng,) pure DEM peak of each Gauss point's REV; None unless every REV has a test."""
    labels = [str(lab) for lab in run.result.mesh["element_rev"]]
    if not all(lab in peaks for lab in labels):
        return None
    per_element = np.array([peaks[lab] for lab in labels])
    ng = len(run.result.mesh["gauss_points"])
    return np.repeat(per_element, ng // len(labels))


def chance(element_peaks: np.ndarray, n: int, band_mean: float) -> float:
    """Share of :data:`DRAWS` random sets of ``n`` of the elements (seed 0), ``element_peaks``
    (ne,) their REVs' DEM peaks, whose mean is at most ``band_mean``, the band's mean over its
    Gauss points."""
    rng = np.random.default_rng(0)
    means = np.array([element_peaks[rng.choice(len(element_peaks), n, replace=False)].mean()
                      for _ in range(DRAWS)])
    return float(np.mean(means <= band_mean + 1e-12))


def band_strength(strength: np.ndarray, dev: np.ndarray,
                  per_element: int) -> tuple[float, float, float]:
    """(mean DEM peak of the band's REVs, that mean over all Gauss points, chance) of one row:
    ``strength`` (ng,) of :func:`point_peaks`, ``dev`` (ng,) the row's cumulative ε_d,
    ``per_element`` Gauss points per element."""
    points = bands.band_points(dev)
    band = float(strength[points].mean())
    specimen = float(strength.mean())
    touched = len(np.unique(np.nonzero(points)[0] // per_element))
    return band, specimen, chance(strength[::per_element], touched, band)
