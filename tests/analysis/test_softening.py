"""The REVs' softening moduli (analysis/softening.py) read off a pure DEM test's curves: a
curve of known secants gives them back, a test that does not soften gives none."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.analysis.softening import shear_softening


def curve(h: float, dilation: float = 0.0):
    """q/σ0 of a test: linear to a peak q 2 at ε_a 0.5 %, then τ = q/2 falls at h per unit of
    γ = 2 ε_a + ε_v to q 1.2 and stays there to 4 %; ε_v grows as dilation × ε_a."""
    ea = np.linspace(0.0, 0.04, 401)
    ev = dilation * ea
    gam = 2 * ea + ev
    gp = gam[50]
    tau = np.where(ea <= 0.005, 1.0 * ea / 0.005, np.maximum(1.0 - h * (gam - gp), 0.6))
    return ea, ev, 2 * tau


@pytest.mark.parametrize("dilation", [0.0, 0.4])
def test_a_linear_softening_branch_gives_its_slope_and_the_mean_secant(dilation):
    h = 20.0
    ea, ev, q = curve(h, dilation)
    steep, mild = shear_softening(ea, ev, q, residual_q=1.2)
    assert steep == pytest.approx(h, rel=0.02)            # the half drop lies on the branch
    gam = 2 * ea + ev
    assert mild == pytest.approx(0.4 / (gam[-1] - gam[50]), rel=1e-9)   # τ drop 0.4 to the end
    assert mild < steep


def test_a_test_that_does_not_soften_has_no_modulus():
    ea = np.linspace(0.0, 0.04, 101)
    q = 2.0 * (1 - np.exp(-ea / 0.005))                   # hardening to its end
    assert np.isnan(shear_softening(ea, 0 * ea, q, residual_q=float(q[-10:].mean()))).all()
    assert np.isnan(shear_softening(ea, 0 * ea, np.full_like(ea, np.nan), np.nan)).all()
