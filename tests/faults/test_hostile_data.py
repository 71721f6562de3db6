"""Non-finite or impossible data in a result file is exit 2 naming the file and the dataset,
before any kernel sees it (issue 19, item 2; ``femdem_cli/io/validate.py``).

Property style: every dataset (and material attribute) of real smoke revs.h5 / selected.h5 /
dem_biaxial.h5 files is given NaN, inf, 0, a negative value, a huge value and a wrong shape, the
file's checksums are resealed (so the checksum check of ``verify`` does not hide the value
check), and each command that reads the file must refuse what the physics cannot use with one
line naming the file and the dataset; what it can use must be accepted.
"""

from __future__ import annotations

import random
import shutil
import time

import h5py
import numpy as np
import pytest

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import dataset, open_result, reseal
from tests.faults.conftest import SMOKE

MUTATIONS = ("nan", "inf", "zero", "negative", "huge", "shape")

# what a mutation of each dataset (by its last name) or attribute (@name) must give:
# True refused (exit 2 naming it), False accepted
REV_RULES = {
    "radius": dict.fromkeys(MUTATIONS, True),
    "position": {"nan": True, "inf": True, "zero": False, "negative": True, "huge": True,
                 "shape": True},
    "cell": dict.fromkeys(MUTATIONS, True),   # zero/negative [0,0] of a diagonal cell: det <= 0
    "velocity": {"nan": True, "inf": True, "zero": False, "negative": False, "huge": True,
                 "shape": True},
    "spin": {"nan": True, "inf": True, "zero": False, "negative": False, "huge": True,
             "shape": True},
    "pair_ft": {"nan": True, "inf": True, "zero": False, "negative": False, "huge": True,
                "shape": True},
    "pair_i": {"nan": True, "inf": True, "negative": True, "huge": True, "shape": True},
    "pair_j": {"nan": True, "inf": True, "negative": True, "huge": True, "shape": True},
    "@kn": {"nan": True, "inf": True, "zero": True, "negative": True, "huge": True},
    "@kt": {"nan": True, "inf": True, "zero": False, "negative": True, "huge": True},
    "@friction": {"nan": True, "inf": True, "zero": False, "negative": True, "huge": True},
    "@damping": {"nan": True, "inf": True, "zero": False, "negative": True, "huge": True},
    "@density": {"nan": True, "inf": True, "zero": True, "negative": True, "huge": True},
    "@pressure": {"nan": True, "inf": True, "zero": True, "negative": True, "huge": True},
    "@stress": {"nan": True, "inf": True, "zero": False, "huge": True},
}
STAGE_RULES = {"stages/grid/position": REV_RULES["position"],
               "stages/grid/cell": REV_RULES["cell"]}
DEM_RULES = {k: {"nan": True, "inf": True, "zero": False, "negative": False, "huge": True,
                 "shape": True}
             for k in ("axial_strain", "q_over_p", "volumetric_strain", "stress", "pf", "cn",
                       "sliding_fraction", "kinetic_energy")}


def mutate(path, obj: str, how: str, rng: random.Random) -> str:
    """Change one entry (a random one) of dataset ``obj`` (``group@attr`` for an attribute) in
    ``path`` as ``how`` says, reseal its checksum; returns the name a message must give."""
    with h5py.File(path, "a") as f:
        if "@" in obj:
            gname, attr = obj.split("@")
            g = f[gname]
            a = np.array(g.attrs[attr], dtype=np.float64)
            flat = a.reshape(-1)
            i = rng.randrange(flat.size)
            flat[i] = {"nan": np.nan, "inf": np.inf, "zero": 0.0, "negative": -abs(flat[i]) - 1,
                       "huge": 1e200}[how]
            g.attrs[attr] = a if a.ndim else a.item()
            return f"{g.name}@{attr}"
        ds = f[obj]
        name = ds.name
        a = ds[()]
        if how == "shape":
            bad = np.zeros(a.shape[:-1] + (a.shape[-1] + 1,) if a.ndim > 1 else a.shape + (2,),
                           dtype=a.dtype)
            del f[obj]
            dataset(f, obj, bad)
            return name
        if a.dtype.kind in "iu":  # pair indices: what a float or signed copy would hold
            if how in ("nan", "inf"):
                a = a.astype(np.float64)
            elif how == "negative":
                a = a.astype(np.int64)
        flat = a.reshape(-1)
        i = rng.randrange(flat.size) if how not in ("zero", "negative") or obj.split("/")[-1] != "cell" else 0
        values = {"nan": lambda v: np.nan, "inf": lambda v: np.inf, "zero": lambda v: 0,
                  "negative": lambda v: -abs(v) - 2,
                  "huge": lambda v: 1e200 if a.dtype.kind == "f" else 10**6}
        flat[i] = values[how](flat[i])
        if a.dtype != ds.dtype:
            del f[obj]
            dataset(f, obj, a)
        else:
            ds[...] = a
            reseal(ds)
        return name


def cases(rules: dict, prefix: str):
    for key, muts in rules.items():
        for how, refused in muts.items():
            obj = f"{prefix}{key}" if key.startswith("@") else f"{prefix}/{key}"
            yield obj, how, refused


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def commands(kind: str, bad, tmp):
    """The commands that read a file of ``kind`` (each with its own fresh --out)."""
    out = tmp / f"out-{time.monotonic_ns()}"
    if kind == "revs":
        yield "select", ("select", bad, "--out", out / "sel.h5")
        yield "plot", ("plot", bad, "--out", out / "fig")
    elif kind == "selected":
        yield "dem-biaxial", ("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", bad,
                              "--set", "labels=[PF-A, PF-B, CN-A, CN-B, RS-A, RS-B]",
                              "--out", out / "bx.h5")
        yield "fem-biaxial", ("fem-biaxial", SMOKE / "fem_homogeneous.yaml", "--revs", bad,
                              "--set", "pattern.labels=[CN-A]", "--out", out / "fem.h5")
        yield "plot", ("plot", bad, "--out", out / "fig")
    else:
        yield "plot", ("plot", bad, "--out", out / "fig")


def check(cli, src, kind, obj, how, refused, tmp, rng):
    bad = tmp / f"{kind}-{obj.replace('/', '_')}-{how}.h5"
    shutil.copy(src, bad)
    name = mutate(bad, obj, how, rng)
    if not refused:  # the physics can use it: the readers take it
        open_result(bad, kind).close()
        return
    with pytest.raises(InputError) as exc:
        open_result(bad, kind).close()
    assert name in str(exc.value) and str(bad) in str(exc.value), exc.value
    for cmd, args in commands(kind, bad, tmp):
        r = cli(*args)
        line = one_line(r.output)
        assert r.exit_code == 2, (cmd, obj, how, r.output)
        assert line.startswith("error: ") and str(bad) in line and name in line, (cmd, line)


def test_revs_datasets(cli, tmp_path, smoke_files):
    rng = random.Random(19)
    with h5py.File(smoke_files[0]) as f:
        group = "/revs/" + rng.choice(sorted(f["revs"]))
    for obj, how, refused in list(cases(REV_RULES, group)) + list(cases(STAGE_RULES, group)):
        check(cli, smoke_files[0], "revs", obj, how, refused, tmp_path, rng)


def test_selected_datasets(cli, tmp_path, smoke_files):
    """selected.h5: CN-A is the REV every command reads (fem-biaxial's pattern names it)."""
    rng = random.Random(20)
    for obj, how, refused in cases(REV_RULES, "/revs/CN-A"):
        check(cli, smoke_files[1], "selected", obj, how, refused, tmp_path, rng)


def test_dem_biaxial_datasets(cli, tmp_path, reference_biaxial):
    rng = random.Random(21)
    with h5py.File(reference_biaxial) as f:
        group = "/runs/" + rng.choice(sorted(f["runs"]))
    for obj, how, refused in cases(DEM_RULES, group):
        check(cli, reference_biaxial, "dem_biaxial", obj, how, refused, tmp_path, rng)


def test_summary_table_non_finite(cli, tmp_path, smoke_files):
    bad = tmp_path / "revs.h5"
    shutil.copy(smoke_files[0], bad)
    with h5py.File(bad, "a") as f:
        t = f["summary"][()]
        t["pf"][1] = np.nan
        f["summary"][...] = t
        reseal(f["summary"])
    r = cli("select", bad, "--out", tmp_path / "sel.h5")
    assert r.exit_code == 2 and "/summary column pf: must be finite" in one_line(r.output)


def test_a_disk_wider_than_its_cell(cli, tmp_path, smoke_files):
    bad = tmp_path / "sel.h5"
    shutil.copy(smoke_files[1], bad)
    with h5py.File(bad, "a") as f:
        ds = f["revs/CN-A/radius"]
        a = ds[()]
        a[0] = 10.0  # the smoke cells are about 6 x 6
        ds[...] = a
        reseal(ds)
    r = cli("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", bad, "--set", "labels=[CN-A]",
            "--out", tmp_path / "bx.h5")
    assert r.exit_code == 2
    assert "/revs/CN-A/radius: a diameter (20) must be below the cell's smallest height" in one_line(r.output)
    assert not (tmp_path / "bx.h5").exists()


@pytest.mark.parametrize("entries,chunked", [(10**9, False), (10**13, True)])
def test_absurd_declared_size_is_refused_before_reading(cli, tmp_path, smoke_files, entries,
                                                        chunked):
    """A small file whose radius declares 8 GB or 80 TB: refused from its metadata, at once."""
    bad = tmp_path / "sel.h5"
    shutil.copy(smoke_files[1], bad)
    with h5py.File(bad, "a") as f:
        del f["revs/CN-A/radius"]
        f["revs/CN-A"].create_dataset("radius", shape=(entries,), dtype="f8",
                                      chunks=(4096,) if chunked else None)
    assert bad.stat().st_size < 10**6
    t0 = time.monotonic()
    r = cli("plot", bad, "--out", tmp_path / "fig")
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert "/revs/CN-A/radius: declares" in line and str(bad) in line
    assert time.monotonic() - t0 < 10  # nothing was allocated (reading 8 GB takes longer)


def test_check_fem_for_the_fem_reader(tmp_path):
    """validate.check_fem (for io/fem_file.read_fem to call): a NaN strain, a step column of
    another length and an element naming a node that does not exist are each refused."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
    from femdem_cli.io import validate

    out = tmp_path / "fem.h5"
    cfg = load_config(SMOKE / "fe_elastic.yaml", FemBiaxialConfig,
                      ["loading.max_axial_strain=0.001"])
    run_fem_biaxial(cfg, out)
    with h5py.File(out) as f:
        validate.check_fem(f, out)  # the real file passes
    for what, edit in [
        ("/steps/axial_strain: must be finite", lambda f: f["steps/axial_strain"].__setitem__(1, np.nan)),
        ("/steps/q_over_p: has shape", lambda f: (f["steps"].__delitem__("q_over_p"),
                                                  f["steps"].create_dataset("q_over_p", data=np.zeros(99)))),
        ("/mesh/elements: must index nodes", lambda f: f["mesh/elements"].__setitem__((0, 0), 10**6)),
    ]:
        bad = tmp_path / "bad.h5"
        shutil.copy(out, bad)
        with h5py.File(bad, "a") as f:
            edit(f)
        with h5py.File(bad) as f, pytest.raises(InputError) as exc:
            validate.check_fem(f, bad)
        assert what in str(exc.value) and str(bad) in str(exc.value)
