"""Figures of a revs.h5 / selected.h5: PF, CN, RS histograms and packing pictures (Fig. 3).

The histograms show the whole population (``/summary``, which a selected.h5 carries too) with
its mean and mean ± std (sample std, ddof = 1, as ``select`` uses) and, for a selected.h5, the
six selected REVs (``/table3``). Packing pictures: one per label in a selected.h5; in a revs.h5
the REVs named by ``revs=`` (default: the first only, a population may hold hundreds).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import open_result
from femdem_cli.io.revs_file import read_summary, rev_names
from femdem_cli.analysis.labels import ordered
from femdem_cli.plots import style
from femdem_cli.plots.packing import Stage, packing_figure

QUANTITIES = ("pf", "cn", "rs")
STAGE_ORDER = ("grid", "shaken")
DECIMALS = {"pf": 4, "cn": 3, "rs": 3}  # as the paper reports them


def mean_std(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    std = float(x.std(ddof=1)) if len(x) > 1 else 0.0
    return float(x.mean()), std


def histogram_figure(summary: dict, marks: dict | None = None) -> Figure:
    """Three panels (PF, CN, RS). ``summary``: quantity → values of the population;
    ``marks``: label → {quantity: value} of the selected REVs, drawn as coloured lines."""
    fig, axes = style.panels(3)
    for ax, q in zip(axes, QUANTITIES):
        x = np.asarray(summary[q], dtype=float)
        mean, std = mean_std(x)
        ax.hist(x, bins="auto", color="0.8", edgecolor="0.4", gid="population")
        ax.axvline(mean, color="k", lw=1.5, label="mean")
        for v in (mean - std, mean + std):
            ax.axvline(v, color="k", lw=1.0, ls=":", label="mean ± std")
        marks = marks or {}
        for k, (label, vals) in enumerate(marks.items()):
            ax.axvline(vals[q], color=style.colour(label, k), ls=style.linestyle(label),
                       lw=1.6, label=label)
        # names at three heights, cycling in value order, so that close neighbours do not clash
        by_value = sorted(marks, key=lambda lab: marks[lab][q])
        for n, label in enumerate(by_value):
            ax.text(marks[label][q], 0.99 - 0.14 * (n % 3), f"{label} ", rotation=90,
                    transform=ax.get_xaxis_transform(), va="top", ha="right", fontsize=7,
                    color=style.colour(label, list(marks).index(label)))
        ax.set_xlabel(style.QUANTITY[q])
        ax.set_ylabel("number of REVs")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        d = DECIMALS[q]
        ax.set_title(f"{q.upper()} = {mean:.{d}f} ± {std:.{d}f}  (n = {len(x)})", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles))  # the two ± std lines share one entry
    fig.legend(uniq.values(), uniq.keys(), loc="outside right center", fontsize=8)
    return fig


def population(f: h5py.File) -> dict:
    s = read_summary(f)
    return {q: s[q] for q in QUANTITIES}


def selected_marks(f: h5py.File) -> dict:
    """label → {pf, cn, rs} in Table III order (falls back to the groups' attributes)."""
    if "table3" in f:
        t = f["table3"][()]
        return {row["label"].decode(): {q: float(row[q]) for q in QUANTITIES} for row in t}
    return {name: {q: float(f["revs"][name].attrs[q]) for q in QUANTITIES}
            for name in ordered(rev_names(f))}


def read_stages(g: h5py.Group) -> list[Stage]:
    """The stored preparation stages of one REV, then its final state."""
    try:
        radius = g["radius"][()]
        kn = float(g.attrs["kn"])
        pressure = float(g.attrs.get("pressure", 1.0))
        stored = g["stages"] if "stages" in g else {}
        names = [n for n in STAGE_ORDER if n in stored] + sorted(n for n in stored
                                                                  if n not in STAGE_ORDER)
        out = [Stage(n, radius, stored[n]["position"][()], stored[n]["cell"][()], kn, pressure)
               for n in names]
        out.append(Stage("final", radius, g["position"][()], g["cell"][()], kn, pressure))
    except KeyError as exc:
        raise InputError(f"{g.file.filename}: REV group {g.name} is incomplete (missing {exc})")
    return out


def plot_revs(path: Path, revs: list[str] | None = None, **_) -> list[tuple[str, Figure]]:
    """Histograms + packing pictures of a revs.h5 or selected.h5."""
    with open_result(path, ("revs", "selected")) as f:
        selected = f.attrs["kind"] == "selected"
        marks = selected_marks(f) if selected else None
        out = [("histograms", histogram_figure(population(f), marks))]
        names = rev_names(f)
        if revs:
            missing = [n for n in revs if n not in names]
            if missing:
                raise InputError(f"{path}: no REV named {', '.join(missing)} "
                                 f"(the file has {', '.join(ordered(names))})")
            chosen = list(revs)
        else:
            chosen = ordered(names) if selected else ordered(names)[:1]
        for name in chosen:
            g = f["revs"][name]
            src = g.attrs.get("source_id")
            title = f"REV {name}" + (f" (population id {src})" if src is not None else "")
            out.append((f"packing_{name}", packing_figure(read_stages(g), title)))
    return out
