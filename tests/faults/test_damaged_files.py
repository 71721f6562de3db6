"""Damaged copies of real result files, fed to every reader: only exit 2 with one line is
accepted, unless the damage hit bytes the file does not use (it reads back identical), where
the command may do its work. Never a traceback, an exit 3, or a crash.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path


from tests.faults.conftest import SMOKE
from tests.faults.helpers import ROOT, env

SEEDS = range(4)


def damage(src: Path, dst: Path, kind: str, seed: int) -> None:
    data = bytearray(src.read_bytes())
    rng = random.Random(f"{kind}-{seed}-{src.name}")
    n = len(data)
    if kind == "truncated":
        data = data[: rng.randint(1, n - 1)]
    elif kind == "zeroed":
        a = rng.randint(0, n - 1)
        length = rng.randint(1, max(1, n // 20))
        data[a:a + length] = bytes(len(data[a:a + length]))
    elif kind == "flipped":
        for _ in range(rng.randint(1, 8)):
            k = rng.randrange(n)
            data[k] ^= 1 << rng.randrange(8)
    dst.write_bytes(bytes(data))


def readers(kind: str, path: Path, out: Path) -> list[list[str]]:
    plot = ["plot", str(path), "--out", str(out / "figs")]
    if kind == "revs":
        return [["select", str(path), "--out", str(out / "s.h5")], plot]
    if kind == "selected":
        return [["dem-biaxial", str(SMOKE / "dem_biaxial.yaml"), "--revs", str(path), "--out",
                 str(out / "bx.h5"), "--set", "labels=[PF-A]", "--set", "max_axial_strain=0.001",
                 "--set", "sample_every=0.0005"], plot]
    if kind == "fem_biaxial":
        return [["fem-biaxial", str(SMOKE / "fe_elastic.yaml"), "--set", "mesh.nx=2", "--set",
                 "mesh.ny=4", "--set", "loading.max_axial_strain=0.004", "--out", str(path),
                 "--resume"], plot]
    return [plot]


def _fem_file(tmp_path: Path) -> Path:
    """A small fem_biaxial file: the FE-only smoke config on a 2 x 4 mesh to 0.4 %."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    cfg = load_config(SMOKE / "fe_elastic.yaml", FemBiaxialConfig,
                      ["mesh.nx=2", "mesh.ny=4", "loading.max_axial_strain=0.004"])
    out = tmp_path / "fem_orig" / "fem.h5"
    out.parent.mkdir()
    run_fem_biaxial(cfg, out)
    return out


def test_every_reader_refuses_damaged_files_in_one_line(tmp_path, smoke_files, reference_biaxial):
    originals = {"revs": smoke_files[0], "selected": smoke_files[1],
                 "dem_biaxial": reference_biaxial, "fem_biaxial": _fem_file(tmp_path)}
    cases = []
    for kind, src in originals.items():
        for how in ("truncated", "zeroed", "flipped"):
            for seed in SEEDS:
                d = tmp_path / f"{kind}-{how}-{seed}"
                d.mkdir()
                bad = d / src.name
                damage(src, bad, how, seed)
                for args in readers(kind, bad, d):
                    cases.append({"args": args, "file": str(bad), "original": str(src)})
    spec = tmp_path / "cases.json"
    spec.write_text(json.dumps(cases))
    p = subprocess.run([sys.executable, "-m", "tests.faults.damage_driver", str(spec)],
                       capture_output=True, text=True, env=env(), cwd=ROOT, timeout=600)
    results = {}
    for line in p.stdout.splitlines():
        rec = json.loads(line)
        if "code" in rec:
            results[rec["i"]] = rec
    assert len(results) == len(cases), (f"the reader crashed on case {len(results)}: "
                                        f"{cases[len(results)]}, rc {p.returncode}: {p.stderr[-2000:]}")
    bad = []
    refused = 0
    for i, c in enumerate(cases):
        r = results[i]
        lines = [ln for ln in r["out"].splitlines() if ln.strip()]
        if r["code"] == 2 and len(lines) == 1 and lines[0].startswith("error: ") \
                and c["file"] in lines[0]:
            refused += 1
            continue
        if r["same"] and r["code"] in (0, 1) and "Traceback" not in r["out"] \
                and "UNCAUGHT" not in r["out"]:
            continue  # the damage missed every byte the file uses
        bad.append((c["args"][0], Path(c["file"]).parent.name, r["code"], r["out"][-300:]))
    assert not bad, "\n".join(map(str, bad))
    assert refused >= len(cases) // 2  # most damage is seen: the test is not vacuous
