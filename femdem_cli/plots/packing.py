"""Pictures of a packing with its force chains (paper Fig. 3): one panel per preparation stage.

Disks are drawn at their wrapped positions inside the periodic cell, with faded periodic images
of those that cross its boundary, so that every contact segment, drawn once from centre i to
centre i + l, ends on a disk. Segment width ∝ normal force (k_n·δ, see
:mod:`femdem_cli.analysis.contact_forces`), scaled per panel by that panel's largest force (the
shaken gas and the compacted packing differ by orders of magnitude).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from femdem_cli.analysis.contact_forces import Contacts, normal_forces
from femdem_cli.plots import style

MAX_LINEWIDTH = 3.0
STAGE_TITLES = {"grid": "ordered (grid)", "shaken": "after shaking",
                "final": "after isotropic compaction"}


@dataclass(frozen=True)
class Stage:
    name: str
    radius: np.ndarray
    position: np.ndarray   # reduced coordinates
    cell: np.ndarray       # columns are the cell vectors
    kn: float
    pressure: float = 1.0  # only to print the largest force as f_n/(P·d̄)


def periodic_images(radius: np.ndarray, s: np.ndarray, cell: np.ndarray):
    """Indices and reduced positions of the images (shift ≠ 0) that may touch a grain in the cell.

    A length d spans d·‖row k of cell⁻¹‖ of reduced coordinate k; an image within r + r_max of
    the cell may be the partner of a contact that crosses the boundary, so it is drawn.
    """
    reach = (radius + radius.max())[:, None]
    margin = reach * np.linalg.norm(np.linalg.inv(cell), axis=1)[None, :]
    idx, pos = [], []
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            if a == 0 and b == 0:
                continue
            sp = s + (a, b)
            inside = np.all((sp > -margin) & (sp < 1.0 + margin), axis=1)
            idx.append(np.nonzero(inside)[0])
            pos.append(sp[inside])
    return np.concatenate(idx), np.concatenate(pos)


def draw_packing(ax, stage: Stage) -> Contacts:
    """Draw one stage on ``ax``; returns its contacts (one segment each, in that order)."""
    s = np.mod(stage.position, 1.0)
    hc = stage.cell
    x = s @ hc.T
    r = stage.radius
    corners = np.array([[0, 0], hc[:, 0], hc[:, 0] + hc[:, 1], hc[:, 1]])
    k, s_img = periodic_images(r, s, hc)
    x_img = s_img @ hc.T
    ax.add_collection(EllipseCollection(2 * r[k], 2 * r[k], 0.0, units="xy",
                                        offsets=x_img, offset_transform=ax.transData,
                                        facecolors="0.93", edgecolors="0.75", linewidths=0.4,
                                        gid="images"))
    ax.add_collection(EllipseCollection(2 * r, 2 * r, 0.0, units="xy", offsets=x,
                                        offset_transform=ax.transData, facecolors="0.82",
                                        edgecolors="0.45", linewidths=0.5, gid="grains"))
    c = normal_forces(r, s, hc, stage.kn)
    fmax = float(c.force.max()) if len(c) else 1.0
    start = x[c.i]
    segments = np.stack([start, start + c.branch], axis=1) if len(c) else np.zeros((0, 2, 2))
    ax.add_collection(LineCollection(segments, linewidths=MAX_LINEWIDTH * c.force / fmax,
                                     colors="#c0392b", capstyle="round", gid="force_chains"))
    ax.add_patch(Polygon(corners, closed=True, fill=False, ec="0.2", lw=1.0, zorder=3))
    every = np.vstack([x - r[:, None], x + r[:, None], x_img - r[k, None], x_img + r[k, None],
                       corners])
    ax.set_xlim(every[:, 0].min(), every[:, 0].max())
    ax.set_ylim(every[:, 1].min(), every[:, 1].max())
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_frame_on(False)  # the cell outline is the frame that matters
    f_txt = f", max f_n/(P d̄) = {fmax / (stage.pressure * 2 * r.mean()):.3g}" if len(c) else ""
    ax.set_xlabel(f"{len(r)} disks, {len(c)} contacts{f_txt}", fontsize=8)
    return c


def packing_figure(stages: list[Stage], title: str = "") -> Figure:
    """One panel per stage, (a), (b), (c) … in the order given."""
    fig, axes = style.panels(len(stages), width=4.0, height=4.3)
    for n, (ax, st) in enumerate(zip(axes, stages)):
        draw_packing(ax, st)
        ax.set_title(f"({chr(97 + n)}) {STAGE_TITLES.get(st.name, st.name)}", fontsize=10)
    if title:
        fig.suptitle(title + " — line width ∝ normal contact force")
    return fig
