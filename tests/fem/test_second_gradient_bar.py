"""The closed form of the 1D softening bar (benchmarks/second_gradient_bar.py) and its law."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from femdem_cli.fem.material import numerical_tangent

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from second_gradient_bar import BarSoftening, closed_form, profile_fwhm  # noqa: E402


def test_the_closed_form_tends_to_the_classical_half_wave():
    """|H| ≪ E: zone 2π √(D/|H|), FWHM of the rate excess π √(D/|H|); a stiffer unloading
    side (|H|/E larger) narrows the zone by arctan √(|H|/E)."""
    D, H = 0.2, -50.0
    w, fwhm = closed_form(D, H, E=1e9)
    assert w == pytest.approx(2 * math.pi * math.sqrt(D / 50.0), rel=1e-4)
    assert fwhm == pytest.approx(math.pi * math.sqrt(D / 50.0), rel=1e-3)
    w2, _ = closed_form(D, H, E=1000.0)
    k = math.sqrt(50.0 / D)
    assert w2 == pytest.approx(2 / k * (math.pi - math.atan(math.sqrt(0.05))), rel=1e-12)
    # the matching conditions: tan(k w/2) = −√(|H|/E)
    assert math.tan(0.5 * k * w2) == pytest.approx(-math.sqrt(0.05), rel=1e-10)


def test_the_bar_law_is_1d_softening_with_its_exact_tangent():
    law = BarSoftening(1000.0, -50.0, 2.0)
    st = law.initial_state(np.array(["strong", "weak"], dtype=object), 1.0)
    h = np.zeros((2, 2, 2))
    h[:, 1, 1] = -0.0015              # past the peak strain (1e-3) of both points
    tr = law.evaluate(st, h)
    s = -tr.stress[:, 1, 1]
    # s = s_p + H (ε − ε_p) on loading, ε_p = (s_p − σ0)/E
    for i, sp in enumerate((2.0, 1.98)):
        assert s[i] == pytest.approx(sp - 50.0 * (0.0015 - (sp - 1.0) / 1000.0), rel=1e-12)
    assert np.allclose(tr.stress[:, 0, 0], -1.0)        # ν = 0: no lateral stress change
    c = law.tangent(st, tr)
    assert np.allclose(c, numerical_tangent(law, st, h, 1e-8), atol=1e-4 * 1000)
    assert np.allclose(c[:, 3, 3], -50.0)


def test_profile_fwhm_of_a_cosine_bump():
    y = np.linspace(-1, 1, 4001)
    f = np.where(np.abs(y) < 0.5, 1 + np.cos(2 * np.pi * y), 0.0)
    assert profile_fwhm(y, f) == pytest.approx(0.5, abs=1e-3)
