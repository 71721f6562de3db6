"""Shear-band measurements on synthetic Gauss-point fields with a known band (analysis/bands.py)."""

import numpy as np
import pytest

from femdem_cli.analysis import bands

H = 0.1                                       # element size of a 10 × 20 grid on 1 × 2


def grid():
    xs = (np.arange(20) + 0.5) * 0.05         # two Gauss points per element each way
    ys = (np.arange(40) + 0.5) * 0.05
    return np.array([(x, y) for y in ys for x in xs])


def band_field(x, angle_deg, width, background=0.01, peak=0.2, noise=0.0, seed=0):
    """ε_d of a straight band through the centre: a top hat of `width` (absolute) across it."""
    a = np.deg2rad(angle_deg)
    normal = np.array([-np.sin(a), np.cos(a)])
    d = (x - [0.5, 1.0]) @ normal
    dev = np.where(np.abs(d) <= width / 2, peak, background)
    rng = np.random.default_rng(seed)
    return dev * (1 + noise * rng.standard_normal(len(dev)))


@pytest.mark.parametrize("angle", [55.0, -60.0, 35.0])
def test_inclination_and_width_of_a_straight_band(angle):
    x = grid()
    b = bands.measure(x, band_field(x, angle, 3 * H, noise=0.05), H)
    assert b.localised
    # measured at most 0.7° over these angles and two more, 8 noise seeds each (4.5° while
    # the centreline was fitted to the top decile alone, a random few of a band's points)
    assert b.inclination == pytest.approx(angle, abs=1.5)
    assert b.width == pytest.approx(3.0, abs=0.75)             # bins of half an element, ±1 bin + edge


@pytest.mark.parametrize("angle", [50.0, -40.0, 35.0])
def test_a_wider_band_measures_wider_at_its_angle(angle):
    """Top hats 2, 4 and 6 elements wide on 10 × 20 (the widest 60 % of the specimen): each
    width to the bin, each angle within 2.5° (measured at most 2.2°). Before the centreline
    left out the bins where a side cuts the band, these were fitted 4°-10° steep and the
    6-element one read 5.5."""
    x = grid()
    for w in (2, 4, 6):
        b = bands.measure(x, band_field(x, angle, w * H), H)
        assert b.width == pytest.approx(w, abs=0.5), w
        assert b.inclination == pytest.approx(angle, abs=2.5), w


def test_scatter_without_a_band_is_not_localised():
    x = grid()
    rng = np.random.default_rng(1)
    dev = 0.02 * (1 + 0.15 * rng.standard_normal(len(x)))      # REV-to-REV scatter of 15 %
    b = bands.measure(x, dev, H)
    assert not b.localised and np.isnan(b.inclination) and b.contrast < bands.LOCALISED


def test_band_beside_a_platen_layer_is_the_oblique_one():
    """A row of large ε_d under the platen (a boundary layer) must not be taken as the band."""
    x = grid()
    dev = band_field(x, -45.0, 2 * H)
    dev[x[:, 1] > 1.9] = 0.3
    b = bands.measure(x, dev, H)
    assert b.inclination == pytest.approx(-45.0, abs=3.0)


def test_onset_is_the_first_row_of_a_lasting_concentration():
    x = grid()
    rng = np.random.default_rng(2)
    rows = [np.zeros(len(x))]
    for k in range(1, 12):
        inc = 1e-3 * (1 + 0.1 * rng.standard_normal(len(x)))
        if k >= 6:                                # from row 6 on the band takes the strain
            inc = np.where(band_field(x, 50.0, 2 * H, background=0.0, peak=1.0) > 0, 8e-3, 2e-4)
        if k == 3:                                # one noisy row: not a band
            inc = inc * np.where(rng.random(len(x)) < 0.1, 5.0, 1.0)
        rows.append(rows[-1] + inc)
    assert bands.onset(np.array(rows)) == 6


def test_the_line_passes_through_the_band():
    x = grid()
    b = bands.measure(x, band_field(x, 60.0, 2 * H), H)
    a = np.deg2rad(b.inclination)
    # distance of the true axis' centre (0.5, 1.0) from the fitted line
    assert abs((np.array([0.5, 1.0]) - b.point) @ [-np.sin(a), np.cos(a)]) < 0.5 * H
    assert b.on_line.sum() >= 0.5 * bands.band_points(band_field(x, 60.0, 2 * H)).sum()
