"""The shear band of a fem_biaxial result, row by row (:mod:`.bands` measures one row).

* :func:`band_rows`: per chosen row, whether the specimen is localised, the band's inclination
  and width, plus the run's onset strains: the ε_d-contrast onset and the first loss of
  ellipticity of the step's secant operator (``/fields/gp_localisation``), and whether the band
  and the first Gauss points to lose ellipticity lie in the weak REV's elements.
* the weak label is the pattern's second one (``labels: [strong, weak]`` of a checkerboard,
  random or imperfection pattern), or a two-REV map's label of fewer elements (the
  imperfection drawn as a map); a homogeneous run has none.
"""

from __future__ import annotations

import numpy as np
import yaml

from femdem_cli.analysis import bands
from femdem_cli.analysis.localisation import first_loss


def gauss_coordinates(result, k: int) -> np.ndarray:
    """(ng, 2) Gauss-point positions in the configuration of row k: the reference positions
    (``/mesh/gauss_points``) moved by the bilinear interpolation of their element's corner
    displacements. The Q8 mid-side terms, left out (analysis reads results, not ``fem/``), bend
    an element's edges; they move a Gauss point by a fraction of the mid-side nodes' offset from
    the chords, far below the element size the band is measured in."""
    nodes = np.asarray(result.mesh["nodes"], dtype=float)
    corners = np.asarray(result.mesh["elements"])[:, :4]          # counter-clockwise from (−1, −1)
    xg = np.asarray(result.mesh["gauss_points"], dtype=float).reshape(len(corners), -1, 2)
    c = nodes[corners]                                             # (ne, 4, 2)
    lo, hi = c.min(axis=1), c.max(axis=1)                          # rectangles in the reference
    xi = 2.0 * (xg - ((lo + hi) / 2)[:, None]) / (hi - lo)[:, None]  # (ne, ngp, 2) in [−1, 1]
    sx = np.array([-1.0, 1.0, 1.0, -1.0])
    sy = np.array([-1.0, -1.0, 1.0, 1.0])
    n = 0.25 * (1 + xi[..., :1] * sx) * (1 + xi[..., 1:] * sy)     # (ne, ngp, 4)
    u = np.asarray(result.fields["displacement"][k], dtype=float)[corners]
    return (xg + np.einsum("egc,eci->egi", n, u)).reshape(-1, 2)


def element_size(result) -> float:
    """Side of a square of the mean reference element area."""
    nodes, elements = np.asarray(result.mesh["nodes"]), np.asarray(result.mesh["elements"])
    c = nodes[elements[:, :4]]                              # corners, counter-clockwise
    area = 0.5 * np.abs(np.sum(c[:, :, 0] * np.roll(c[:, :, 1], -1, 1)
                               - np.roll(c[:, :, 0], -1, 1) * c[:, :, 1], axis=1))
    return float(np.sqrt(area.mean()))


def measure_row(result, k: int) -> bands.Band:
    return bands.measure(gauss_coordinates(result, k), result.fields["gp_dev_strain"][k],
                         element_size(result))


def profile_row(result, k: int) -> bands.Profile | None:
    """Row k's ε_d excess across its band (:func:`.bands.profile`), None if not localised."""
    return bands.profile(gauss_coordinates(result, k), result.fields["gp_dev_strain"][k],
                         element_size(result))


def weak_label(result) -> str | None:
    try:
        pattern = (yaml.safe_load(str(result.attrs.get("config", ""))) or {}).get("pattern", {})
    except yaml.YAMLError:
        return None
    labels = pattern.get("labels") or []
    if pattern.get("kind") in ("checkerboard", "random", "imperfection") and len(labels) == 2:
        return str(labels[1])
    if pattern.get("kind") == "map":
        # a map of two REVs names no roles: the one of fewer elements is the inclusion (an
        # imperfection drawn as a map, e.g. on a finer mesh); equal counts name none
        names, counts = np.unique([str(lab) for lab in result.mesh["element_rev"]],
                                  return_counts=True)
        if len(names) == 2 and counts[0] != counts[1]:
            return str(names[np.argmin(counts)])
    return None


def weak_points(result) -> np.ndarray | None:
    """(ng,) bool: Gauss points of the weak REV's elements (None without a weak label)."""
    weak = weak_label(result)
    if weak is None:
        return None
    return np.repeat(np.array([str(lab) == weak for lab in result.mesh["element_rev"]]), 4)


def _strain(ea: np.ndarray, k: int | None) -> float:
    return float(ea[k]) if k is not None else float("nan")


def band_rows(result, rows: list[int]) -> list[dict]:
    """One dict per row k of ``rows``: axial_strain, localised, contrast, inclination_deg,
    width_elements, through_weak, weak_share, onset_strain, ellipticity_lost_strain,
    first_loss_in_weak (the three weak-REV keys "—" for a run without a weak REV)."""
    dev = np.asarray(result.fields["gp_dev_strain"], dtype=float)
    ea = np.asarray(result.steps["axial_strain"], dtype=float)
    h = element_size(result)
    weak = weak_points(result)
    start = bands.onset(dev)
    loc = np.asarray(result.fields["gp_localisation"], dtype=float)[1:]   # row 0: the initial C
    lost = first_loss(loc)
    lost = None if lost is None else lost + 1
    in_weak = None
    if lost is not None and weak is not None:
        in_weak = bool(np.any(weak & np.isfinite(loc[lost - 1]) & (loc[lost - 1] <= 0.0)))
    out = []
    for k in rows:
        b = bands.measure(gauss_coordinates(result, k), dev[k], h)
        through = share = None
        if weak is not None and b.localised:
            through = bool(np.any(b.on_line & weak))
            share = float(np.sum(bands.band_points(dev[k]) & weak)
                          / max(1, np.sum(bands.band_points(dev[k]))))
        out.append({"axial_strain": float(ea[k]), "localised": b.localised,
                    "contrast": b.contrast, "inclination_deg": b.inclination,
                    "width_elements": b.width, "through_weak": through, "weak_share": share,
                    "onset_strain": _strain(ea, start), "ellipticity_lost_strain": _strain(ea, lost),
                    "first_loss_in_weak": in_weak})
    for row in out:                              # no weak REV: nothing to say, not "None"
        for key in ("through_weak", "weak_share", "first_loss_in_weak"):
            if row[key] is None:
                row[key] = "—"
    return out
