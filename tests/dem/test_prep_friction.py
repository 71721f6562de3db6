"""Friction during compaction (``preparation.friction``, docs/pf_question.md): unset, the
preparation is the paper's frictionless one bit for bit; set, it gives the looser, less connected
packing of a frictional jamming, held at sigma = -P I by normal and tangential forces."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.dem.prepare import Preparation, measures, prepare
from femdem_cli.errors import InputError

from .conftest import params

N = 60
SEEDS = (0, 1, 2)
MU = 0.5


def _prep(seed: int, **kw):
    st, info, _ = prepare(np.random.default_rng(seed), Preparation(n_particles=N, **kw),
                          params(), keep_stages=False)
    assert info["equilibrium_reached"], (seed, kw, info["criteria"])
    return st


@pytest.fixture(scope="module")
def packings():
    return {mu: [_prep(s, friction=mu) for s in SEEDS] for mu in (None, MU)}


def test_friction_unset_or_zero_is_the_frictionless_preparation():
    a = _prep(SEEDS[0])
    for b in (_prep(SEEDS[0], friction=None), _prep(SEEDS[0], friction=0.0)):
        for k in ("s", "v", "w", "hc", "ft", "pi", "pj"):
            assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert np.all(a.ft == 0.0)


def test_friction_in_compaction_loosens_the_packing(packings):
    mat = params()
    m0 = [measures(st, mat.with_(friction=0.0)) for st in packings[None]]
    m1 = [measures(st, mat.with_(friction=MU)) for st in packings[MU]]
    pf0, pf1 = np.array([m["pf"] for m in m0]), np.array([m["pf"] for m in m1])
    cn0, cn1 = np.array([m["cn"] for m in m0]), np.array([m["cn"] for m in m1])
    # 2D jamming: frictionless disks are isostatic, CN -> 2d = 4 from above (kappa = 1000 adds
    # a few contacts); with mu = 0.5 tangential forces carry load and CN falls toward d + 1 = 3
    assert np.all(cn0 > 3.9) and np.all(cn1 < 3.7), (cn0, cn1)
    # PF: frictionless polydisperse disks jam near 0.845, mu = 0.5 near 0.80. Measured at 60
    # disks over seeds 0-4: 0.843-0.848 against 0.795-0.813, pair drops 0.031-0.053 (mean
    # 0.042, the frictional scatter ~0.008): a pair dropping less than 0.015 is >3 sd off
    assert np.all(pf0 - pf1 > 0.015), (pf0, pf1)


def test_frictional_hold_is_at_the_pressure_with_tangential_forces(packings):
    mat = params()
    for st in packings[MU]:
        assert np.any(st.ft[: st.npair] != 0.0)
        m = measures(st, mat.with_(friction=MU))
        # the hold ends at |sigma_ii + P| <= 1e-3 P; the re-measure one step later moves it
        # by far less than the 1e-5 P margin
        assert np.abs(np.diag(m["stress"]) + 1.0).max() <= 1e-3 + 1e-5, m["stress"]
        # the stored history is part of that equilibrium: without it (friction 0) the normal
        # forces alone are not at -P I
        m0 = measures(st, mat.with_(friction=0.0))
        assert np.abs(m0["stress"] - m["stress"]).max() > 1e-3, (m0["stress"], m["stress"])


def test_negative_preparation_friction_is_an_input_error(tmp_path):
    p = tmp_path / "revs.yaml"
    p.write_text("count: 1\npreparation: {friction: -0.1}\n")
    with pytest.raises(InputError, match="preparation.friction"):
        load_config(p, GenerateConfig, [])
    assert GenerateConfig().preparation.friction is None
