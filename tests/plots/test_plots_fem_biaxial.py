"""fem_biaxial figures: response, convergence, REV pattern (Fig. 8), deviatoric strain maps
(Figs. 9-12), drawn from real FE-only smoke runs (linear elastic, 5 x 10 Q8, a few seconds)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from typer.testing import CliRunner

os.environ.setdefault("NUMBA_CACHE_DIR", "/tmp/nc_femplot")

import femdem_cli.cli  # noqa: E402,F401  (every subcommand registered)
from femdem_cli.analysis.localisation import first_loss  # noqa: E402
from femdem_cli.commands.common import app  # noqa: E402
from femdem_cli.errors import InputError  # noqa: E402
from femdem_cli.io.h5 import reseal  # noqa: E402
from femdem_cli.io.fem_file import read_fem  # noqa: E402
from femdem_cli.plots import PLOTTERS, plot_files, style  # noqa: E402
from femdem_cli.plots.fem_biaxial import (  # noqa: E402
    convergence_figure, fields_figure, pattern_figure, plot_fem_biaxial, response_figure)
from femdem_cli.plots.localisation import localisation_figure  # noqa: E402
from femdem_cli.plots.mesh_maps import BOUNDARY_ORDER  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NX, NY, W, H = 5, 10, 1.0, 2.0
CHECKER = ["pattern.kind=checkerboard", 'pattern.labels=["A","B"]']


def run_smoke(path: Path, overrides=None) -> Path:
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    cfg = load_config(ROOT / "configs/smoke/fe_elastic.yaml", FemBiaxialConfig, overrides)
    assert (cfg.mesh.nx, cfg.mesh.ny, cfg.mesh.width, cfg.mesh.height) == (NX, NY, W, H)
    run_fem_biaxial(cfg, path)
    return path


@pytest.fixture(scope="session")
def fem_files(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("plots_fem")
    return {"homogeneous": run_smoke(tmp / "fem.h5"),
            "checkerboard": run_smoke(tmp / "checker.h5", CHECKER)}


@pytest.fixture
def fem_copy(fem_files, tmp_path):
    """A writable copy of the homogeneous file, to plant known values in."""
    dst = tmp_path / "edited.h5"
    shutil.copy(fem_files["homogeneous"], dst)
    return dst


def curves(ax):
    return [line for line in ax.lines if line.get_gid() == "curve"]


def gid(ax, name):
    return [c for c in ax.collections if c.get_gid() == name]


def map_panels(fig):
    """Mesh panels (the colour bar's axes carry no element collection)."""
    return [ax for ax in fig.axes if gid(ax, "elements")]


def polygons(coll) -> np.ndarray:
    return np.array([p.vertices[:8] for p in coll.get_paths()])


def shoelace(v: np.ndarray) -> np.ndarray:
    x, y = v[..., 0], v[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def test_registered_for_fem_biaxial():
    assert PLOTTERS["fem_biaxial"] is plot_fem_biaxial


def test_response_two_panels_stored_curves(fem_files):
    r = read_fem(fem_files["homogeneous"])
    fig = response_figure(r)
    assert len(fig.axes) == 2
    for ax, key, ylab in zip(fig.axes, ("q_over_p", "volumetric_strain"),
                             (style.DEVIATOR, style.VOLUMETRIC)):
        (line,) = curves(ax)
        assert np.array_equal(line.get_xdata(), r.steps["axial_strain"])
        assert np.array_equal(line.get_ydata(), r.steps[key])
        assert ax.get_xlabel() == style.AXIAL_STRAIN and "compression > 0" in ax.get_xlabel()
        assert ax.get_ylabel().replace("\n", " ") == ylab
    assert "< 0: contraction" in fig.axes[1].get_ylabel()
    # compression loading: q grows, the sample contracts (elastic, ν = 0.2)
    assert r.steps["q_over_p"][-1] > 0 and r.steps["volumetric_strain"][-1] < 0
    (peak,) = gid(fig.axes[0], "peak")
    k = int(np.argmax(r.steps["q_over_p"]))
    np.testing.assert_allclose(peak.get_offsets()[0],
                               [r.steps["axial_strain"][k], r.steps["q_over_p"][k]])


def test_convergence_panels_skip_initial_row(fem_files):
    r = read_fem(fem_files["homogeneous"])
    fig = convergence_figure(r)
    assert len(fig.axes) == 2
    ea = r.steps["axial_strain"][1:]
    for ax, key in zip(fig.axes, ("iterations", "step_size")):
        (line,) = curves(ax)
        assert np.array_equal(line.get_xdata(), ea)
        assert np.array_equal(line.get_ydata(), r.steps[key][1:])
        assert not gid(ax, "cuts")  # the smoke run converges without cuts
    assert fig.axes[1].get_yscale() == "log"
    # the configured bounds from the stored config
    (lo,) = [ln for ln in fig.axes[1].lines if ln.get_gid() == "min_step"]
    assert lo.get_ydata()[0] == pytest.approx(5.0e-5)


def test_convergence_marks_step_cuts(fem_copy):
    with h5py.File(fem_copy, "r+") as f:
        cuts = f["steps/step_cuts"][()]
        cuts[[3, 5]] = [1, 2]
        f["steps/step_cuts"][...] = cuts
        reseal(f["steps/step_cuts"])  # a planted value, not damage
    r = read_fem(fem_copy)
    fig = convergence_figure(r)
    for ax, key in zip(fig.axes, ("iterations", "step_size")):
        (marks,) = gid(ax, "cuts")
        want = np.column_stack([r.steps["axial_strain"][[3, 5]], r.steps[key][[3, 5]]])
        np.testing.assert_allclose(marks.get_offsets(), want)
        assert "3 in all" in marks.get_label()
    # a file without /steps/step_cuts (older layout) still draws, unmarked
    with h5py.File(fem_copy, "r+") as f:
        del f["steps/step_cuts"]
    fig = convergence_figure(read_fem(fem_copy))
    assert all(not gid(ax, "cuts") and len(curves(ax)) == 1 for ax in fig.axes)


def test_pattern_polygons_and_colours(fem_files):
    r = read_fem(fem_files["checkerboard"])
    fig = pattern_figure(r)
    (ax,) = fig.axes
    (coll,) = gid(ax, "elements")
    verts = polygons(coll)
    assert verts.shape == (NX * NY, 8, 2)
    # boundary order through the 8 nodes: the reference mesh, each polygon a counter-clockwise
    # W/nx x H/ny square (a corner/mid-side mix-up would self-intersect and change the area)
    np.testing.assert_allclose(verts, r.mesh["nodes"][r.mesh["elements"][:, BOUNDARY_ORDER]])
    np.testing.assert_allclose(shoelace(verts), (W / NX) * (H / NY))
    # colours: one per label, as the legend says, and the checkerboard alternates
    legend = {h.get_label().split(" (")[0]: h.get_facecolor() for h in fig.legends[0].legend_handles}
    assert set(legend) == {"A", "B"} and legend["A"] != legend["B"]
    labels = list(r.mesh["element_rev"])
    faces = coll.get_facecolors()
    for face, lab in zip(faces, labels):
        assert tuple(face) == pytest.approx(legend[lab])
    ix, iy = np.arange(NX * NY) % NX, np.arange(NX * NY) // NX
    centres = verts.mean(axis=1)
    np.testing.assert_allclose(centres, np.column_stack([(ix + 0.5) * W / NX, (iy + 0.5) * H / NY]))
    a_face = np.array(to_rgba(legend["A"]))
    is_a = np.all(np.isclose(faces, a_face), axis=1)
    assert np.array_equal(is_a, (ix + iy) % 2 == (0 if labels[0] == "A" else 1))
    assert is_a.sum() == 25
    # homogeneous: a single label, a single colour
    fig = pattern_figure(read_fem(fem_files["homogeneous"]))
    assert [h.get_label() for h in fig.legends[0].legend_handles] == ["elastic (50)"]
    assert len({tuple(c) for c in gid(fig.axes[0], "elements")[0].get_facecolors()}) == 1


def test_fields_last_step_on_deformed_mesh(fem_copy):
    # plant distinct Gauss-point values: element e's mean is then (4e + 1.5) scaled, which a
    # wrong Gauss-point → element mapping could not reproduce
    with h5py.File(fem_copy, "r+") as f:
        d = f["fields/gp_dev_strain"][()]
        d[-1] = 1e-4 * np.arange(d.shape[1])
        f["fields/gp_dev_strain"][...] = d
        reseal(f["fields/gp_dev_strain"])  # a planted value, not damage
    r = read_fem(fem_copy)
    fig = fields_figure(r, [r.n_steps - 1])
    (ax,) = map_panels(fig)
    (coll,) = gid(ax, "elements")
    assert len(coll.get_paths()) == NX * NY
    means = r.fields["gp_dev_strain"][-1].reshape(NX * NY, 4).mean(axis=1)
    np.testing.assert_allclose(coll.get_array(), means)
    np.testing.assert_allclose(coll.get_array(), 1e-4 * (4 * np.arange(NX * NY) + 1.5))
    x = r.mesh["nodes"] + r.fields["displacement"][-1]
    verts = polygons(coll)
    np.testing.assert_allclose(verts, x[r.mesh["elements"][:, BOUNDARY_ORDER]])
    # deformed indeed: the top came down by ε_a·H
    assert verts[..., 1].max() == pytest.approx(H * (1 - r.steps["axial_strain"][-1]))
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel().startswith("cumulative deviatoric")


def test_fields_chosen_steps_share_a_scale(fem_files):
    path = fem_files["homogeneous"]
    r = read_fem(path)
    items = dict(plot_fem_biaxial(path, steps=[3, -1, 3], strains=[0.005]))
    fig = items["fields"]
    k5 = int(np.argmin(np.abs(r.steps["axial_strain"] - 0.005)))
    rows = sorted({3, k5, r.n_steps - 1})
    panels = map_panels(fig)
    assert len(panels) == len(rows) == 3
    norms = set()
    for ax, k in zip(panels, rows):
        (coll,) = gid(ax, "elements")
        assert len(coll.get_paths()) == NX * NY
        np.testing.assert_allclose(coll.get_array(),
                                   r.fields["gp_dev_strain"][k].reshape(-1, 4).mean(axis=1))
        assert ax.get_title().startswith(f"step {k},")
        norms.add((coll.norm.vmin, coll.norm.vmax))
    assert len(norms) == 1
    with pytest.raises(InputError, match="no step 99"):
        plot_fem_biaxial(path, steps=[99])


def test_localisation_elastic_never_lost(fem_files):
    """Linear elastic, ν = 0.2: the acoustic tensor stays positive definite at every step, so
    the last step is mapped and the title says ellipticity was never lost."""
    r = read_fem(fem_files["homogeneous"])
    assert first_loss(r.fields["gp_localisation"]) is None
    assert np.all(r.fields["gp_localisation"] > 0)
    fig = localisation_figure(r)
    a, b = fig.axes[:2]  # map, curve (then the colour bar)
    assert "never lost" in a.get_title() and f"last step {r.n_steps - 1}" in a.get_title()
    (coll,) = gid(a, "elements")
    np.testing.assert_allclose(coll.get_array(),
                               r.fields["gp_localisation"][-1].reshape(-1, 4).min(axis=1))
    assert not gid(a, "lost")
    (line,) = curves(b)
    np.testing.assert_allclose(line.get_ydata(), r.fields["gp_localisation"].min(axis=1))


def test_localisation_maps_first_loss(fem_copy):
    """A Gauss point planted ≤ 0 from step 4 on (and another from step 6): step 4 is mapped,
    its element alone outlined, coloured by the minimum of its four Gauss points."""
    with h5py.File(fem_copy, "r+") as f:
        loc = f["fields/gp_localisation"][()]
        loc[4:, 4 * 17 + 2] = -3.0
        loc[6:, 4 * 30 + 1] = -1.0
        f["fields/gp_localisation"][...] = loc
        reseal(f["fields/gp_localisation"])  # a planted value, not damage
    r = read_fem(fem_copy)
    assert first_loss(r.fields["gp_localisation"]) == 4
    fig = localisation_figure(r)
    a, b = fig.axes[:2]
    assert a.get_title().startswith("(a) first loss of ellipticity: step 4,")
    assert "1 of 200 Gauss points" in a.get_title()
    (coll,) = gid(a, "elements")
    values = coll.get_array()
    assert values[17] == -3.0 and np.all(np.delete(values, 17) > 0)
    assert coll.norm.vcenter == 0.0  # red below 0, blue above, whatever the range
    (lost,) = gid(a, "lost")
    x = r.mesh["nodes"] + r.fields["displacement"][4]
    np.testing.assert_allclose(polygons(lost), x[r.mesh["elements"][[17]][:, BOUNDARY_ORDER]])
    (mark,) = [ln for ln in b.lines if ln.get_gid() == "step"]
    assert mark.get_xdata()[0] == pytest.approx(r.steps["axial_strain"][4])


def test_plot_files_names(fem_files, tmp_path):
    written = plot_files([fem_files["checkerboard"]], tmp_path, fmt="svg")
    assert [p.name for p in written] == [f"checker_{n}.svg" for n in
                                         ("response", "convergence", "pattern", "fields",
                                          "localisation")] + ["checker_band.md", "checker_band.csv"]


def test_cli_plot_fem_file(fem_files, tmp_path):
    out = tmp_path / "figs"
    res = CliRunner().invoke(app, ["plot", str(fem_files["homogeneous"]), "--out", str(out)])
    assert res.exit_code == 0, res.output
    listed = [Path(ln) for ln in res.stdout.splitlines() if ln.strip()]
    assert sorted(p.name for p in listed) == sorted(
        [f"fem_{n}.png" for n in ("response", "convergence", "pattern", "fields", "localisation")]
        + ["fem_band.md", "fem_band.csv"])
    assert all(p.parent == out and p.stat().st_size > 0 for p in listed)


def test_band_planted_in_the_fields_is_measured_and_drawn(fem_copy, tmp_path):
    """A band of ε_d at -55° planted from the middle row on: the band table reports it
    localised at that inclination, with its onset at the row it was planted, and the fields map
    of the last row draws its line; the rows before it are not localised."""
    from femdem_cli.analysis.run_bands import band_rows, gauss_coordinates
    with h5py.File(fem_copy, "r+") as f:
        dev = f["fields/gp_dev_strain"][()]
        k0 = len(dev) // 2
        r0 = read_fem(fem_copy)
        for k in range(k0, len(dev)):
            x = gauss_coordinates(r0, k)
            d = (x - [0.5, 1.0]) @ [np.sin(np.deg2rad(55.0)), np.cos(np.deg2rad(55.0))]
            dev[k] = dev[k0 - 1] + (k - k0 + 1) * np.where(np.abs(d) < 0.15, 0.05, 0.001)
        f["fields/gp_dev_strain"][...] = dev
        reseal(f["fields/gp_dev_strain"])
    r = read_fem(fem_copy)
    rows = band_rows(r, [k0 - 1, r.n_steps - 1])
    assert not rows[0]["localised"] and rows[1]["localised"]
    assert rows[1]["inclination_deg"] == pytest.approx(-55.0, abs=3.0)
    assert rows[1]["onset_strain"] == pytest.approx(r.steps["axial_strain"][k0])
    fig = fields_figure(r, [r.n_steps - 1])
    assert [ln for ln in fig.axes[0].lines if ln.get_gid() == "band"]
    written = plot_files([fem_copy], tmp_path, fmt="png")
    table = (tmp_path / "edited_band.csv").read_text().splitlines()
    assert table[0].startswith("axial_strain,localised") and "True" in table[-1]
    assert any(p.name == "edited_band.md" for p in written)


def test_label_colours_stay_distinct_past_the_palette():
    from femdem_cli.plots.mesh_maps import label_colours

    # a draw pattern of 12 REVs (fem/patterns.py): 12 distinct colours, not the palette's 6 twice
    twelve = label_colours([f"{i:03d}" for i in range(12)] * 4)
    assert len(twelve) == 12 and len(set(twelve.values())) == 12
    # the paper's labels keep their own colours
    assert label_colours(["CN-A", "CN-B"]) == {"CN-A": style.COLOURS["CN-A"],
                                               "CN-B": style.COLOURS["CN-B"]}
