"""Runner of ``select``: the six labelled REVs of paper Table III.

PF-A / PF-B: closest to mean + / - std of PF; CN-A / CN-B likewise for CN; RS-A: the largest
RS; RS-B: the smallest |RS| among those not yet chosen. On a clash the next closest is taken,
so the six are distinct. The std is the sample standard deviation (ddof = 1). REVs that did
not reach their equilibrium level are left out of the statistics and of the choice (and counted
in the file's ``excluded_not_in_equilibrium``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import dataset, open_result, reading
from femdem_cli.io.outputs import atomic_result, check_writable
from femdem_cli.io.revs_file import check_complete, read_summary, rev_names
from femdem_cli.status import Status, write as write_status

LABELS = ("PF-A", "PF-B", "CN-A", "CN-B", "RS-A", "RS-B")
MEANING = {"PF-A": "Mean+STD", "PF-B": "Mean-STD", "CN-A": "Mean+STD", "CN-B": "Mean-STD",
           "RS-A": "Maximum", "RS-B": "Minimum abs(RS)"}


def choose(ids: list[str], pf: np.ndarray, cn: np.ndarray, rs: np.ndarray) -> list[dict]:
    """Return Table III rows: label, meaning, target, id, pf, cn, rs."""
    if len(ids) < len(LABELS):
        raise InputError(f"select needs at least {len(LABELS)} REVs, the file has {len(ids)}")
    taken: set[int] = set()
    rows = []

    def pick(label, target, key):
        order = np.argsort(key, kind="stable")
        k = next(int(i) for i in order if int(i) not in taken)
        taken.add(k)
        rows.append({"label": label, "meaning": MEANING[label], "target": float(target),
                     "id": ids[k], "pf": float(pf[k]), "cn": float(cn[k]), "rs": float(rs[k])})

    for name, x in (("PF", pf), ("CN", cn)):
        mean, std = x.mean(), x.std(ddof=1)
        pick(f"{name}-A", mean + std, np.abs(x - (mean + std)))
        pick(f"{name}-B", mean - std, np.abs(x - (mean - std)))
    pick("RS-A", rs.max(), -rs)
    pick("RS-B", 0.0, np.abs(rs))
    return rows


def table3_markdown(rows: list[dict]) -> str:
    lines = ["| Notation | Meaning | Target | REV | PF | CN | RS |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['meaning']} | {r['target']:.4f} | {r['id']} | "
                     f"{r['pf']:.4f} | {r['cn']:.4f} | {r['rs']:.4f} |")
    return "\n".join(lines) + "\n"


def table3_csv(rows: list[dict]) -> str:
    out = ["label,meaning,target,rev,pf,cn,rs"]
    for r in rows:
        out.append(f"{r['label']},{r['meaning']},{r['target']:.6g},{r['id']},{r['pf']:.6g},"
                   f"{r['cn']:.6g},{r['rs']:.6g}")
    return "\n".join(out) + "\n"


def table_paths(out: Path) -> tuple[Path, Path]:
    """The Markdown and CSV side files of a selected.h5."""
    return out.with_suffix(".table3.md"), out.with_suffix(".table3.csv")


def run_select(revs: Path, out: Path, *, overwrite: bool = False) -> list[dict]:
    revs, out = Path(revs), Path(out)
    check_writable(out, overwrite, inputs=[revs], kind="selected")
    with open_result(revs, "revs") as src, reading(revs, "its REVs"):
        check_complete(src)
        summ = read_summary(src)
        ids = [x.decode() for x in summ["id"]]
        missing = sorted(set(ids) - set(rev_names(src)))
        if missing:
            raise InputError(f"{revs}: /summary names REVs with no group under /revs: "
                             f"{', '.join(missing)} (inconsistent file)")
        # a REV that never reached its equilibrium level is counted, never selected
        ok = summ["equilibrium"] if "equilibrium" in summ.dtype.names else np.ones(len(ids), bool)
        keep = np.flatnonzero(ok)
        rows = choose([ids[k] for k in keep], summ["pf"][keep], summ["cn"][keep], summ["rs"][keep])
        md, csv = table_paths(out)
        # the tables are replaced together with the file, never one without the other
        with atomic_result(out, "selected", src.attrs.get("config", ""),
                           int(src.attrs.get("seed", -1)), overwrite=overwrite, inputs=[revs],
                           side_texts={md: table3_markdown(rows), csv: table3_csv(rows)}) as f:
            f.attrs["source"] = str(revs)
            grp = f.create_group("revs")
            for r in rows:
                src.copy(src["revs"][r["id"]], grp, name=r["label"])
                grp[r["label"]].attrs["source_id"] = r["id"]
            table = np.array([(r["label"].encode(), r["meaning"].encode(), r["target"],
                               r["id"].encode(), r["pf"], r["cn"], r["rs"]) for r in rows],
                             dtype=[("label", "S32"), ("meaning", "S32"), ("target", "f8"),
                                    ("rev", "S32"), ("pf", "f8"), ("cn", "f8"), ("rs", "f8")])
            dataset(f, "table3", table)
            # Table III of the whole population, for the histograms
            src.copy(src["summary"], f, name="summary")
            f.attrs["excluded_not_in_equilibrium"] = int(len(ids) - len(keep))
            write_status(f.attrs, Status.COMPLETED)
    return rows
