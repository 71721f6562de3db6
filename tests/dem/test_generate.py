"""The REV generation protocol (SPEC section 4) on the smoke population: the final state is at
sigma = -P I, overlaps are small, the stored attributes are those of the stored state; and the
population does not depend on the worker count."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.experiments.generate import run_generate

from .conftest import all_pairs, pair_geometry

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def recomputed(g):
    """PF, CN and stress of a stored REV, recomputed in numpy from its datasets and material
    attributes, independently of the engine (friction 0 as in the preparation: the stored
    tangential history is zero, so only the spring-dashpot normal force acts)."""
    r, s, hc, v, w = (g[k][()] for k in ("radius", "position", "cell", "velocity", "spin"))
    a = g.attrs
    kn, alpha, rho = a["kn"], a["damping"], a["density"]
    assert np.all(g["pair_ft"][()] == 0.0)
    i, j = all_pairs(len(r))
    l, d, ov = pair_geometry(s, hc, r, i, j)
    c = ov > 0.0
    i, j, l, d, ov = i[c], j[c], l[c], d[c], ov[c]
    n = l / d[:, None]
    m = rho * np.pi * r ** 2
    mij = m[i] * m[j] / (m[i] + m[j])
    vn = np.sum((v[j] - v[i]) * n, axis=1)
    fn = np.maximum(0.0, kn * ov - 2.0 * alpha * np.sqrt(kn * mij) * vn)
    carrying = fn > 0.0
    f = fn[:, None] * n
    area = abs(np.linalg.det(hc))
    sigma = -np.einsum("ka,kb->ab", f, l) / area
    grains = np.unique(np.concatenate([i[carrying], j[carrying]]))
    return {"pf": np.pi * np.sum(r ** 2) / area, "cn": 2.0 * carrying.sum() / len(grains),
            "stress": sigma, "max_overlap": float(np.max(ov / (r[i] + r[j]))),
            "rattlers": len(r) - len(grains)}


def test_smoke_revs_stress_within_preparation_tolerance(smoke_revs_path):
    P = 1.0
    with h5py.File(smoke_revs_path, "r") as f:
        worst = {name: float(np.abs(np.diag(f["revs"][name].attrs["stress"]) + P).max())
                 for name in f["revs"]}
    # the hold ends with |sigma_ii + P| <= 1e-3 P (SPEC 4, step 3). The stored stress is
    # re-measured one step later with the cell fixed; at E* <= 1e-8 one step moves the stress
    # by far less than the 1e-5 P margin allowed here
    assert all(w <= 1e-3 * P + 1e-5 for w in worst.values()), worst


def test_smoke_revs_stored_attributes(smoke_revs_path):
    P = 1.0
    with h5py.File(smoke_revs_path, "r") as f:
        assert f.attrs["sign_convention"] == "tension_positive"
        names = list(f["revs"])
        assert len(names) == 6
        for name in names:
            g = f["revs"][name]
            a = g.attrs
            assert a["equilibrium_reached"], name
            sig = a["stress"]
            # isotropic confinement, whatever the servo detail: within 1% of -P I
            assert np.abs(np.diag(sig) + P).max() <= 1e-2 * P, (name, sig)
            # no shear strain was applied ("orthogonal wall driving"): the cell stays diagonal
            hc = g["cell"][()]
            assert hc[0, 1] == 0.0 and hc[1, 0] == 0.0
            # frictionless preparation: central forces, so the stress is symmetric to round-off
            assert abs(sig[0, 1] - sig[1, 0]) <= 1e-12
            rc = recomputed(g)
            # overlaps of a P = 1, kappa = 1000 packing are ~ P d / k_n = 1e-3 d; 1e-2 is a
            # blow-up guard with a margin of ~3 over the largest measured (3e-3)
            assert rc["max_overlap"] < 1e-2, (name, rc["max_overlap"])
            assert a["pf"] == pytest.approx(rc["pf"], rel=1e-12)
            assert a["cn"] == pytest.approx(rc["cn"], rel=1e-12)
            assert a["rattlers"] == rc["rattlers"]
            assert np.abs(sig - rc["stress"]).max() <= 1e-10 * P
            assert a["rs"] == pytest.approx(-sig[0, 1] / P, rel=1e-12)
            # radii: r_max / r_min <= 2.5, mean diameter 1 (section 3 of the SPEC)
            r = g["radius"][()]
            assert r.max() / r.min() <= 2.5 * (1 + 1e-12)
            assert 2.0 * r.mean() == pytest.approx(1.0, rel=1e-12)
        # the summary table lists the same numbers
        for row in f["summary"][()]:
            g = f["revs"][row["id"].decode()]
            assert row["pf"] == g.attrs["pf"] and row["cn"] == g.attrs["cn"]
            assert row["rs"] == g.attrs["rs"]


def test_population_independent_of_workers(tmp_path):
    over = ["count=3", "n_particles=30"]
    ser = load_config(ROOT / "configs/smoke/revs.yaml", GenerateConfig,
                      over + ["executor.kind=serial", "executor.workers=1"])
    par = load_config(ROOT / "configs/smoke/revs.yaml", GenerateConfig,
                      over + ["executor.kind=process", "executor.workers=2"])
    run_generate(ser, tmp_path / "serial.h5")
    run_generate(par, tmp_path / "process.h5")
    with h5py.File(tmp_path / "serial.h5", "r") as a, h5py.File(tmp_path / "process.h5", "r") as b:
        assert list(a["revs"]) == list(b["revs"]) == ["000", "001", "002"]
        for name in a["revs"]:
            ga, gb = a["revs"][name], b["revs"][name]
            for k in ("radius", "position", "velocity", "spin", "cell", "pair_i", "pair_j",
                      "pair_ft"):
                assert np.array_equal(ga[k][()], gb[k][()]), (name, k)
            for k in ("pf", "cn", "rs", "stress", "steps_shake", "steps_compaction", "steps_hold"):
                assert np.array_equal(ga.attrs[k], gb.attrs[k]), (name, k)
        # different assemblies (the seeds do differ between k)
        assert not np.array_equal(a["revs/000/radius"][()], a["revs/001/radius"][()])
