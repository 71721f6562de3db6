"""Markdown and CSV tables of stored results (no computation beyond ranking stored numbers and
reading the softening moduli off stored curves)."""

from __future__ import annotations

import csv as _csv
import io
import math

from femdem_cli.analysis.softening import shear_softening
from femdem_cli.plots import style

BIAXIAL_COLUMNS = ("label", "group", "peak_q", "strain_at_peak", "residual_q", "H_steep",
                   "H_mild", "rank", "group_rank", "status")
BIAXIAL_HEADER = ("REV", "group", "peak q/σ0", "ε_a at peak", "residual q/σ0",
                  "softening modulus steep", "softening modulus mild", "rank", "rank in group",
                  "status")


def _num(run: dict, key: str) -> float:
    v = run.get(key)
    return float(v) if v is not None else math.nan


def biaxial_rows(runs: list[dict], ranking: dict | None = None) -> list[dict]:
    """One row per run: stored peak, strain at peak, residual and rank.

    ``H_steep``/``H_mild``: the softening moduli (``analysis/softening.py``) from its stored
    curves (σ0 units: what ``fem.regularisation.softening`` takes). ``rank`` is the stored one
    (or, where a run has none, ``strong``/``weak`` from the file's root ranking);
    ``group_rank`` ranks each pair of the paper's Table V (PF, CN, RS groups) by stored peak:
    the stronger is ``strong``.
    """
    ranking = ranking or {}
    rows = []
    for r in runs:
        label = r["label"]
        rank = str(r.get("rank") or "")
        if not rank:
            rank = next((k for k in ("strong", "weak") if ranking.get(k) == label), "")
        steep, mild = shear_softening(r["axial_strain"], r["volumetric_strain"],
                                      r["q_over_p"], _num(r, "residual_q"))
        rows.append({"label": label, "group": style.group_of(label),
                     "peak_q": _num(r, "peak_q"), "strain_at_peak": _num(r, "strain_at_peak"),
                     "residual_q": _num(r, "residual_q"), "H_steep": steep, "H_mild": mild,
                     "rank": rank, "group_rank": "", "status": str(r.get("status", ""))})
    for g in style.GROUPS:
        pair = [row for row in rows if row["group"] == g and not math.isnan(row["peak_q"])]
        if len(pair) == 2:
            hi = max(pair, key=lambda row: row["peak_q"])
            for row in pair:
                row["group_rank"] = "strong" if row is hi else "weak"
    return rows


def markdown(rows: list[dict], columns=BIAXIAL_COLUMNS, header=BIAXIAL_HEADER,
             formats: dict | None = None, default: str = ".4f") -> str:
    """A Markdown table; a float is written with ``formats[column]`` (else ``default``), NaN
    as "—" (not measured); a ``|`` in a value (sweep run names may hold one) is escaped."""
    formats = formats or {}

    def cell(c, v):
        if isinstance(v, float):
            return "—" if math.isnan(v) else format(v, formats.get(c, default))
        return str(v).replace("|", "\\|")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(c, row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def csv(rows: list[dict], columns=BIAXIAL_COLUMNS) -> str:
    """CSV (quoted only where a value holds a comma or a quote), floats to 10 digits."""
    def cell(v):
        return f"{v:.10g}" if isinstance(v, float) else str(v)
    out = io.StringIO()
    w = _csv.writer(out, lineterminator="\n")
    w.writerow(columns)
    w.writerows([cell(row[c]) for c in columns] for row in rows)
    return out.getvalue()


def grouped_items(prefix: str, groups: list, figure, rows: list[dict], columns, header,
                  formats: dict, note: str) -> list:
    """``<prefix>_<stem>`` figure per group (its first run's stem), then ``<prefix>.md`` (the
    rows and ``note``) and ``<prefix>.csv``; nothing without groups."""
    if not groups:
        return []
    items = [(f"{prefix}_{g[0].stem}", figure(g)) for g in groups]
    items.append((f"{prefix}.md", markdown(rows, columns, header, formats, ".4g") + note))
    items.append((f"{prefix}.csv", csv(rows, columns)))
    return items
