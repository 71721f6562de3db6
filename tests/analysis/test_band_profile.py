"""The ε_d profile across a band (analysis/bands.profile) on a synthetic Gauss-point field with a
Gaussian band, whose FWHM is known in closed form, and its agreement with bands.measure."""

import math

import numpy as np
import pytest

from femdem_cli.analysis import bands
from femdem_cli.analysis import second_gradient as sg
from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh

NX, NY = 20, 40
H = 1.0 / NX                                  # element size of the 20 × 40 mesh on 1 × 2
X = gauss_point_coordinates(rectangle_mesh(1.0, 2.0, NX, NY))   # (3200, 2): 2 × 2 per element
BASE, PEAK = 0.01, 0.2
TO_SIGMA = 1.0 / (2 * math.sqrt(2 * math.log(2)))               # FWHM → σ of a Gaussian


def gaussian_band(angle_deg: float, fwhm: float, shift: float = 0.0) -> np.ndarray:
    """ε_d (ng,): BASE + PEAK exp(−d²/2σ²) of the distance d from a line through the
    specimen's centre moved by ``shift`` along its normal, σ of a Gaussian ``fwhm`` wide."""
    a = np.deg2rad(angle_deg)
    d = (X - [0.5, 1.0]) @ np.array([-np.sin(a), np.cos(a)]) - shift
    return BASE + PEAK * np.exp(-0.5 * (d / (fwhm * TO_SIGMA)) ** 2)


def expected(dev: np.ndarray, fwhm: float) -> tuple[float, float]:
    """(FWHM, m) of the excess over the median: excess = PEAK (g(d) − m), m the Gaussian g at
    the median point, half of its maximum where g = (1 + m)/2: d = σ √(2 ln(2/(1 + m)))."""
    m = (float(np.median(dev)) - BASE) / PEAK
    return 2 * fwhm * TO_SIGMA * math.sqrt(2 * math.log(2 / (1 + m))), m


@pytest.mark.parametrize("elements", [2, 3, 4])
@pytest.mark.parametrize("angle", [40.0, -55.0, 30.0, 62.0])
@pytest.mark.parametrize("shift", [0.0, 0.3 * H, 0.55 * H])
def test_the_profile_of_a_gaussian_band_has_its_closed_form_fwhm(elements, angle, shift):
    dev = gaussian_band(angle, elements * H, shift)
    p = bands.profile(X, dev, H)
    true, m = expected(dev, elements * H)
    # the half-maximum run is whole bins (h/2): each of its two edges is the boundary of the
    # bin the true crossing lies in, so it is off by less than a bin, together less than h
    # (measured: within 0.01 h on 32 of these 36 bands, h/2 on the other 4)
    assert abs(p.span - true) < H
    assert p.width == p.span            # two elements or more: no floor
    # the profile is the one measure takes its width from
    assert p.width == pytest.approx(bands.measure(X, dev, H).width * H, rel=1e-12)
    steps = np.diff(p.distance) / (0.5 * H)                 # bins h/2, the empty ones left out
    assert np.allclose(steps, np.round(steps), atol=1e-9) and steps.min() > 0.5
    # distance 0 is the middle of the half-maximum run, within h/2 of the band's line (each
    # edge within a bin of its crossing): the peak bin, whose centre lies within h/4 of the
    # line, is within 3h/4 of 0, and no bin exceeds the excess on the line
    assert abs(p.distance[np.argmax(p.excess)]) <= 0.75 * H
    assert p.excess.max() <= PEAK * (1 - m)


@pytest.mark.parametrize("elements", [6, 8])
@pytest.mark.parametrize("shift", [0.0, 0.3 * H, 0.55 * H])
def test_a_band_wider_than_its_top_decile_measures_its_fwhm_about_its_centreline(elements,
                                                                                  shift):
    """A band 6 or 8 elements wide holds more than the top decile of a 1 × 2 specimen's points
    (0.1 × 2 / 1.3 of length ≈ 0.15 < 0.3 across): the Hough strip as wide as the band then
    fits the top decile over a range of angles (measured 6° off the band), and across that
    strip the Gaussian is cut obliquely: 0.2 h to 1.6 h too wide, as the width was measured
    before. Across the centreline it is the bin's error of the narrow bands (measured: at most
    0.47 h). The second gradient's bands are that wide on fine meshes
    (docs/regularisation.md)."""
    for angle in (40.0, -55.0, 30.0, 62.0):
        dev = gaussian_band(angle, elements * H, shift)
        p = bands.profile(X, dev, H)
        assert abs(p.span - expected(dev, elements * H)[0]) < H, angle
        b = bands.measure(X, dev, H)
        assert p.width == pytest.approx(b.width * H, rel=1e-12)
        assert abs(b.inclination - angle) < 1.0     # measured: at most 0.62°


def test_a_one_element_band_is_floored_at_h_as_measure_floors_it():
    """A band under half an element wide has a half-maximum run of one bin (h/2); measure
    reports at least one element, and so does the profile's width (its span stays h/2)."""
    dev = gaussian_band(45.0, 0.4 * H)
    p = bands.profile(X, dev, H)
    assert p.span == pytest.approx(0.5 * H) and p.width == pytest.approx(H)
    assert p.width == pytest.approx(bands.measure(X, dev, H).width * H, rel=1e-12)


def test_no_band_no_profile():
    rng = np.random.default_rng(1)
    dev = 0.02 * (1 + 0.15 * rng.standard_normal(len(X)))     # REV-to-REV scatter, no band
    assert bands.profile(X, dev, H) is None


def test_the_shear_of_v_is_the_radius_of_mohrs_circle():
    """½ γ_max of sym(v): e for pure shear diag(e, −e), γ/2 for a simple shear γ, 0 for a
    rotation and for an isotropic expansion (no shear), the same in a rotated frame."""
    e, gam, w = 0.01, 0.03, 0.2
    v = np.array([[[e, 0], [0, -e]], [[0, gam], [0, 0]], [[0, -w], [w, 0]], [[e, 0], [0, e]]])
    assert sg.shear(v) == pytest.approx([e, gam / 2, 0.0, 0.0], abs=1e-15)
    c, s = math.cos(0.3), math.sin(0.3)
    rot = np.array([[c, -s], [s, c]])
    assert sg.shear(rot @ v @ rot.T) == pytest.approx(sg.shear(v), abs=1e-15)
