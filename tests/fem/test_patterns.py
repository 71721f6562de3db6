"""Each pattern assigns the labels it promises (paper Fig. 8 and 12)."""

import numpy as np
import pytest

from femdem_cli.fem.patterns import build_pattern, needs_resolution, resolve_labels


def grid(labels, nx, ny):
    return np.asarray(labels).reshape(ny, nx)             # [iy, ix], iy = 0 the bottom row


def test_homogeneous():
    lab = build_pattern("homogeneous", 5, 10, ["CN-A"])
    assert lab.shape == (50,) and set(lab) == {"CN-A"}


def test_checkerboard_alternates_in_both_directions():
    g = grid(build_pattern("checkerboard", 5, 10, ["strong", "weak"]), 5, 10)
    assert g[0, 0] == "strong"
    assert np.all(g[:, 1:] != g[:, :-1]) and np.all(g[1:, :] != g[:-1, :])
    assert (g == "strong").sum() == 25


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.5, 1.0])
def test_random_honours_fraction_and_seed(fraction):
    a = build_pattern("random", 5, 10, ["PF-A", "PF-B"], weak_fraction=fraction, seed=4)
    assert (a == "PF-B").sum() == round(fraction * 50) and set(a) <= {"PF-A", "PF-B"}
    b = build_pattern("random", 5, 10, ["PF-A", "PF-B"], weak_fraction=fraction, seed=4)
    assert np.array_equal(a, b)


def test_random_seed_changes_the_draw():
    a = build_pattern("random", 5, 10, ["s", "w"], weak_fraction=0.5, seed=1)
    b = build_pattern("random", 5, 10, ["s", "w"], weak_fraction=0.5, seed=2)
    assert not np.array_equal(a, b)


def test_imperfection_marks_exactly_one_element():
    g = grid(build_pattern("imperfection", 5, 10, ["CN-B", "CN-A"], element=[1, 3]), 5, 10)
    assert (g == "CN-A").sum() == 1 and g[3, 1] == "CN-A"
    with pytest.raises(ValueError, match="outside"):
        build_pattern("imperfection", 5, 10, ["a", "b"], element=[5, 0])


def test_map_rows_are_top_first():
    rows = [["a", "b", "c"], ["d", "e", "f"]]             # top row first, as drawn
    g = grid(build_pattern("map", 3, 2, rows=rows), 3, 2)
    assert list(g[1]) == ["a", "b", "c"] and list(g[0]) == ["d", "e", "f"]
    with pytest.raises(ValueError, match="shape"):
        build_pattern("map", 2, 2, rows=rows)


def test_resolve_hook():
    lab = build_pattern("checkerboard", 2, 2, ["strong", "weak"])
    assert needs_resolution(lab)
    out = resolve_labels(lab, {"strong": "CN-B", "weak": "CN-A"})
    assert list(out) == ["CN-B", "CN-A", "CN-A", "CN-B"] and not needs_resolution(out)
