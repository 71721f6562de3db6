"""The shear band of a biaxial run, measured from its per-Gauss-point cumulative ε_d.

Pure functions over arrays; ``x`` (ng, 2) are Gauss-point coordinates in the configuration of
the row measured, ``dev`` (ng,) the cumulative deviatoric strain there, ``h`` the element size.

Definitions (decisions; the paper draws bands but does not measure them):

* **band points**: the top decile of ε_d (at least 4 points).
* **localised**: their mean ε_d is at least ``LOCALISED`` = 2 × the median over the specimen
  (a 5 × 10 CN-A specimen: 1.03-1.10 in its rows' increments before the peak).
* **the band's line**: a Hough search over oblique directions (10°-80° from the horizontal
  either way, 0.5° apart) and offsets for the strip holding the most band points (each counts
  once, so a long band beats a short cluster of large ε_d): first strips one element wide,
  then strips as wide as the band measured about that line (a strip narrower than the band
  fits inside it over a range of angles; one as wide fits only when aligned), then turned onto
  the line through the band's centres along its length (``_centreline``). The element rows
  touching the platens are left out of the fit: under a smooth platen they carry as much ε_d
  as the band (measured on 5 × 10 CN-A), a boundary layer that would pull the line towards the
  horizontal. One line is fitted: a band reflected at a platen, an X of two bands or a wedge
  under the platen gives its dominant branch (5 × 10 CN-A at 8 %: −18°, where the strain has
  spread over the top three rows; −37° to −47° from 3 to 6 %; measured before the centreline
  left out the bins a side cuts, 2026-12-24).
* **inclination**: of that line from the horizontal, in degrees, signed: > 0 rising to the
  right, < 0 falling; |θ| is what the paper's 45° ± φ/2 discussion compares.
* **width**: full width at half maximum of the ε_d excess across the line (points within the
  band's length, binned by distance at h/2), in elements; :func:`profile` returns that binned
  profile (what ``femdem plot``'s regularisation comparison draws). It is taken about the
  centreline: about the Hough strip a band wider than the top decile of the points (a
  second-gradient band on a fine mesh) is cut obliquely and read up to 1.5 h too wide
  (tests/analysis/test_band_profile.py).
* **onset**: the first row whose increment of ε_d since the previous row has a top decile
  ``ONSET`` = 2 × the row's mean increment, and keeps it for the next two rows (one noisy row
  is not a band).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DECILE = 0.9
LOCALISED = 2.0
ONSET = 2.0
# oblique directions only: a strip along a platen or a side is a boundary layer (measured: the
# row under a smooth platen carries as much ε_d as the band), not a band crossing the specimen
_ANGLES = np.deg2rad(np.concatenate([np.arange(10.0, 80.1, 0.5), np.arange(100.0, 170.1, 0.5)]))


@dataclass(frozen=True)
class Band:
    localised: bool
    contrast: float          # mean ε_d of the band points / median ε_d
    inclination: float       # degrees from the horizontal, signed (nan if not localised)
    width: float             # elements (nan if not localised)
    on_line: np.ndarray      # (ng,) bool: band points within the fitted strip
    point: np.ndarray        # (2,) a point of the line (nan if not localised)


def band_points(dev: np.ndarray) -> np.ndarray:
    """(ng,) bool: the top decile of ε_d (ties included), at least 4 points."""
    dev = np.asarray(dev, dtype=float)
    k = max(4, int(np.ceil((1.0 - DECILE) * len(dev))))
    cut = np.sort(dev)[-min(k, len(dev))]
    return dev >= cut


def contrast(dev: np.ndarray) -> float:
    dev = np.asarray(dev, dtype=float)
    med = float(np.median(dev))
    top = float(dev[band_points(dev)].mean())
    return top / med if med > 0 else (np.inf if top > 0 else 1.0)


def _dominant_strip(x: np.ndarray, width: float) -> tuple[float, float]:
    """(angle of the line's direction, offset along its normal) of the strip of this width
    that holds the most points x (eight phases of the strips' grid per direction)."""
    best = (-np.inf, 0.0, 0.0)
    for a in _ANGLES:
        d = x @ np.array([-np.sin(a), np.cos(a)])
        lo = d.min()
        for shift in np.arange(8) / 8.0:
            b = np.floor((d - lo) / width + shift).astype(int)
            sums = np.bincount(b)
            j = int(np.argmax(sums))
            if sums[j] > best[0]:
                best = (float(sums[j]), float(a), float(lo + (j + 0.5 - shift) * width))
    return best[1], best[2]


def measure(x: np.ndarray, dev: np.ndarray, h: float) -> Band:
    """The band of one row; x (ng, 2), dev (ng,), h element size."""
    x = np.asarray(x, dtype=float)
    dev = np.asarray(dev, dtype=float)
    c = contrast(dev)
    top = band_points(dev)
    if not c >= LOCALISED:
        return Band(False, c, np.nan, np.nan, np.zeros(len(dev), bool), np.full(2, np.nan))
    line = _line(x, dev, h, top)
    theta = float(np.degrees(line.angle))
    theta = theta - 180.0 if theta > 90.0 else theta
    dist = (x - line.point) @ np.array([-np.sin(line.angle), np.cos(line.angle)])
    on_line = top & (np.abs(dist) <= 0.5 * line.width + 0.5 * h)
    return Band(True, c, theta, line.width / h, on_line, line.point)


@dataclass(frozen=True)
class _Line:
    angle: float             # the band's direction (radians from the horizontal)
    point: np.ndarray        # (2,) a point of its centreline
    width: float             # its FWHM about that line, specimen units (at least h)
    dist: np.ndarray         # (m,) distances from the line of the points the width is
    across: np.ndarray       # (m,) measured on, and their excess


def _line(x: np.ndarray, dev: np.ndarray, h: float, top: np.ndarray) -> _Line:
    """The band's centreline (the strip search, turned onto the band's centres) and the
    profile across it that the width is the FWHM of. Across the Hough strip itself a band
    wider than the top decile reads wide: the strip fits it obliquely (up to 1.5 h too wide
    at 6 elements, tests/analysis/test_band_profile.py); across the centreline it does not."""
    strip = _strip(x, dev, h, top)
    box = x[strip.interior].min(axis=0), x[strip.interior].max(axis=0)
    inner = strip.interior
    a, point = _centreline(x[inner], strip.excess[inner], strip.angle, strip.offset,
                           strip.width, h, box)
    dist = (x - point) @ np.array([-np.sin(a), np.cos(a)])
    along = x @ np.array([np.cos(a), np.sin(a)])
    span = along[strip.fit & (np.abs(dist) <= strip.width)]
    if len(span) == 0:     # the turn moved the line off every band point: keep the strip's
        return _Line(a, point, strip.width, strip.dist, strip.across)
    inside = strip.interior & (along >= span.min()) & (along <= span.max())
    width = max(_fwhm(dist[inside], strip.excess[inside], h), h)
    return _Line(a, point, width, dist[inside], strip.excess[inside])


@dataclass(frozen=True)
class _Strip:
    excess: np.ndarray       # (ng,) ε_d over its median, clipped at 0
    fit: np.ndarray          # (ng,) bool: the band points the line is fitted to
    interior: np.ndarray     # (ng,) bool: the points the width may be measured on
    angle: float             # the strip's direction (radians from the horizontal)
    offset: float            # its middle's offset along the normal
    width: float             # the band's width, specimen units (at least h)
    dist: np.ndarray         # (m,) distances from the middle of the points the width is
    across: np.ndarray       # (m,) measured on, and their excess


def _strip(x: np.ndarray, dev: np.ndarray, h: float, top: np.ndarray) -> _Strip:
    """The strip search of :func:`measure` (the module's "band's line", before the centreline)
    and the profile across the strip."""
    excess = np.clip(dev - float(np.median(dev)), 0.0, None)
    y = x[:, 1]
    interior = (y < y.max() - 0.6 * h) & (y > y.min() + 0.6 * h)     # not the platens' rows
    fit = top & interior
    if fit.sum() < 4:
        fit, interior = top, np.ones(len(y), bool)
    width = h
    for _ in range(2):     # a strip as wide as the band is the one aligned with it
        a, off = _dominant_strip(x[fit], width)
        normal = np.array([-np.sin(a), np.cos(a)])
        dist = x @ normal - off
        along = x @ np.array([np.cos(a), np.sin(a)])
        span = along[fit & (np.abs(dist) <= width)]
        inside = interior & (along >= span.min()) & (along <= span.max())
        width = max(_fwhm(dist[inside], excess[inside], h), h)
    return _Strip(excess, fit, interior, a, off, width, dist[inside], excess[inside])


def _centreline(x, excess, a, off, width, h, box) -> tuple[float, np.ndarray]:
    """The strip's angle corrected by a line through the band's centres: the excess-weighted
    mean distance of the points within ``width`` of the strip's middle, in bins one element long
    along it, only those across which that window lies inside ``box`` ((lo (2,), hi (2,)),
    the points measured on; if fewer than 5, those whose window's middle half does): where a
    side cuts the band its centre is pulled off the line (bands 4–6 elements wide on 10 × 20
    were fitted 4°–10° steep with the end bins alone dropped). All the points, not the top
    decile: in a band wider than it the top decile is a random few of the band's points.
    The strip search alone is ambiguous by about a Gauss-point spacing over the band's
    length; the centres are not. Returns (angle, a point of the line)."""
    normal = np.array([-np.sin(a), np.cos(a)])
    direction = np.array([np.cos(a), np.sin(a)])
    dist = x @ normal - off
    along = x @ direction
    near = np.abs(dist) <= width
    start = along[near].min()
    b = np.floor((along[near] - start) / h).astype(int)
    w = excess[near]
    tot = np.bincount(b, weights=w)
    mid = off * normal + (start + (np.arange(len(tot)) + 0.5) * h)[:, None] * direction
    for reach in (width, 0.5 * width, 0.0):   # the whole window inside; else its middle
        ends = [mid + side * reach * normal for side in (-1.0, 1.0)]
        whole = np.all([(e >= box[0] - 1e-12).all(1) & (e <= box[1] + 1e-12).all(1)
                        for e in ends], axis=0)
        ok = (tot > 0) & whole
        ok[[0, -1]] = False
        if ok.sum() >= 5:
            break
    if ok.sum() < 3:
        return a, off * normal + float(np.mean(along[near])) * direction
    centres = np.bincount(b, weights=w * dist[near])[ok] / tot[ok]
    pos = np.bincount(b, weights=w * along[near])[ok] / tot[ok]
    slope, icpt = np.polyfit(pos, centres, 1)
    mid = float(pos.mean())
    return float(a + np.arctan(slope)), (off + icpt + slope * mid) * normal + mid * direction


def _binned(dist: np.ndarray, excess: np.ndarray, h: float) -> tuple[int, np.ndarray]:
    """(first bin's index, mean excess per bin (nb,), NaN where empty): bins h/2 wide,
    bin b covering [b, b + 1) × h/2 of ``dist``."""
    bw = 0.5 * h
    b = np.floor(dist / bw).astype(int)
    b0 = b.min()
    sums = np.bincount(b - b0, weights=excess)
    counts = np.bincount(b - b0)
    return int(b0), np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def _half_max(prof: np.ndarray) -> tuple[int, int]:
    """First and last bin of the run about the maximum at or above half of it (empty bins
    bridged)."""
    j = int(np.nanargmax(prof))
    half = 0.5 * prof[j]
    lo = hi = j
    while lo - 1 >= 0 and (np.isnan(prof[lo - 1]) or prof[lo - 1] >= half):
        lo -= 1
    while hi + 1 < len(prof) and (np.isnan(prof[hi + 1]) or prof[hi + 1] >= half):
        hi += 1
    return lo, hi


def _fwhm(dist: np.ndarray, excess: np.ndarray, h: float) -> float:
    """Full width at half maximum of the binned profile excess(dist), bins h/2."""
    bw = 0.5 * h
    lo, hi = _half_max(_binned(dist, excess, h)[1])
    return (hi - lo + 1) * bw


@dataclass(frozen=True)
class Profile:
    """The ε_d excess across a band, as :func:`measure` takes its width from."""
    distance: np.ndarray     # (nb,) bin centres: distance from the band's middle along its
    #                          normal, specimen units (bins h/2; empty bins left out)
    excess: np.ndarray       # (nb,) mean ε_d excess over the specimen's median in each bin
    span: float              # the half-maximum run of bins (its FWHM), specimen units
    width: float             # max(span, h): :attr:`Band.width` × h


def profile(x: np.ndarray, dev: np.ndarray, h: float) -> Profile | None:
    """The profile across the band of one row (x (ng, 2), dev (ng,), h as :func:`measure`),
    None where the row is not localised. The points are those whose FWHM :func:`measure`
    gives as the band's width (within the band's length, the platens' rows left out), binned
    as it bins them. Distances are from the middle of the half-maximum run of bins (the
    band's middle as the profile shows it; the centreline the bins are laid from, the line
    the maps draw, lies within an element of it)."""
    x = np.asarray(x, dtype=float)
    dev = np.asarray(dev, dtype=float)
    if not contrast(dev) >= LOCALISED:
        return None
    line = _line(x, dev, h, band_points(dev))
    b0, prof = _binned(line.dist, line.across, h)
    lo, hi = _half_max(prof)
    bw = 0.5 * h
    centres = (np.arange(len(prof)) + b0 + 0.5) * bw
    middle = 0.5 * (centres[lo] + centres[hi])
    keep = np.isfinite(prof)
    span = (hi - lo + 1) * bw
    return Profile(centres[keep] - middle, prof[keep], span, max(span, h))


def onset(dev_rows: np.ndarray, persist: int = 3) -> int | None:
    """First row k whose ε_d increment (k-1 → k) has a top decile ≥ ONSET × its mean, for
    ``persist`` rows running; dev_rows (k, ng) cumulative ε_d per row. None if never."""
    d = np.diff(np.asarray(dev_rows, dtype=float), axis=0)
    hit = np.zeros(len(d), bool)
    for k, inc in enumerate(d):
        m = inc.mean()
        hit[k] = m > 0 and inc[band_points(inc)].mean() >= ONSET * m
    for k in range(len(hit) - persist + 1):
        if hit[k:k + persist].all():
            return k + 1
    return None
