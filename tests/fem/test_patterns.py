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


def test_draw_holds_every_rev_of_its_set_balanced_and_seeded():
    ids = [f"{i:03d}" for i in range(0, 24, 2)]                 # 12 REVs of a revs.h5
    a = build_pattern("draw", 5, 10, ids, seed=7)
    counts = {i: int((a == i).sum()) for i in ids}
    # 50 elements over 12 REVs: 2 of them on 5 elements, the other 10 on 4, each REV present
    assert sorted(counts.values()) == [4] * 10 + [5] * 2
    assert np.array_equal(a, build_pattern("draw", 5, 10, ids, seed=7))
    assert not np.array_equal(a, build_pattern("draw", 5, 10, ids, seed=8))
    # placed by the permutation, not in label order along the rows
    assert not np.array_equal(a[:12], np.array(ids, dtype=object))


def test_draw_config_wants_distinct_labels_and_a_seed():
    from pydantic import ValidationError

    from femdem_cli.config.fem_biaxial import PatternConfig

    PatternConfig(kind="draw", labels=["000", "001", "002"], seed=1)
    for bad in ({"labels": ["000", "000"], "seed": 1}, {"labels": ["000"], "seed": 1},
                {"labels": ["000", "001"]}, {"labels": ["000", "001"], "seed": 1,
                                             "weak_fraction": 0.5}):
        with pytest.raises(ValidationError):
            PatternConfig(kind="draw", **bad)
