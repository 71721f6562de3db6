"""``femdem plot`` on the command line: files written, and exit 2 on bad input naming the file."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

import femdem_cli.cli  # noqa: F401  (every subcommand: with one alone, Typer drops its name)
import femdem_cli.commands.plot  # noqa: F401
from femdem_cli.commands.common import app
from femdem_cli.io.h5 import write_provenance

runner = CliRunner()


def invoke(*args):
    res = runner.invoke(app, ["plot", *map(str, args)])
    return res, res.output  # click ≥ 8.2: stdout and stderr, interleaved


def test_cli_plot_writes_and_lists_files(biaxial_file, tmp_path):
    res, text = invoke(biaxial_file[0], "--out", tmp_path / "figs", "--format", "svg")
    assert res.exit_code == 0, text
    listed = [Path(ln) for ln in res.stdout.splitlines() if ln.strip()]
    assert len(listed) == 4
    assert all(p.exists() and p.stat().st_size > 0 for p in listed)
    assert {p.suffix for p in listed} == {".svg", ".md", ".csv"}


def truncated(path: Path, src: Path) -> Path:
    data = src.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    return path


def foreign(path: Path) -> Path:
    with h5py.File(path, "w") as f:
        f.create_dataset("x", data=[1, 2, 3])
    return path


def unfinished_sweep(path: Path) -> Path:
    """A sweep.h5 whose runner was killed before its summary: its kind alone does not say so."""
    with h5py.File(path, "w") as f:
        write_provenance(f, "sweep")
    return path


@pytest.mark.parametrize("make,message", [
    (lambda tmp, good: truncated(tmp / "cut.h5", good), "truncated"),
    (lambda tmp, good: foreign(tmp / "other.h5"), "not a femdem result file"),
    (lambda tmp, good: unfinished_sweep(tmp / "sweep.h5"), "has no /summary yet"),
    (lambda tmp, good: tmp / "absent.h5", "not found"),
])
def test_cli_plot_bad_input_exits_2_naming_the_file(biaxial_file, tmp_path, make, message):
    bad = make(tmp_path, biaxial_file[0])
    # the good file first: nothing is drawn when any input is bad
    res, text = invoke(biaxial_file[0], bad, "--out", tmp_path / "figs")
    assert res.exit_code == 2, text
    assert bad.name in text and message in text
    assert not (tmp_path / "figs").exists()


def test_cli_plot_passes_map_options(biaxial_file, tmp_path, monkeypatch):
    """--strain/--step (repeatable, negative steps too) and --deformation-scale reach the
    plotters as strains/steps/deformation_scale."""
    import femdem_cli.plots

    seen = {}
    monkeypatch.setattr(femdem_cli.plots, "plot_files",
                        lambda files, out, **kw: seen.update(kw) or [])
    res, text = invoke(biaxial_file[0], "--out", tmp_path, "--strain", "0.0035", "--strain",
                       "0.08", "--step", "-1", "--deformation-scale", "5")
    assert res.exit_code == 0, text
    assert seen["strains"] == [0.0035, 0.08] and seen["steps"] == [-1]
    assert seen["deformation_scale"] == 5.0 and seen["revs"] is None


def test_cli_plot_unknown_format_exits_2(biaxial_file, tmp_path):
    res, text = invoke(biaxial_file[0], "--out", tmp_path, "--format", "bmp")
    assert res.exit_code == 2 and "bmp" in text


def test_cli_plot_two_inputs_with_one_name_keep_both_figure_sets(biaxial_file, tmp_path):
    """plot a/x.h5 b/x.h5: each input's figures under its own name, none written over."""
    from tests.plots.conftest import write_biaxial

    a, b = tmp_path / "a" / "dem_biaxial.h5", tmp_path / "b" / "dem_biaxial.h5"
    a.parent.mkdir()
    b.parent.mkdir()
    a.write_bytes(biaxial_file[0].read_bytes())
    write_biaxial(b)
    res, text = invoke(a, b, "--out", tmp_path / "figs")
    assert res.exit_code == 0, text
    listed = [Path(ln).name for ln in res.stdout.splitlines() if ln.strip()]
    assert len(listed) == len(set(listed)) == 8  # 4 per input, all distinct
    assert {n.split("_dem_biaxial_")[0] for n in listed} == {"a", "b"}
    # the same file named twice is drawn once, under its plain name
    res, text = invoke(a, a, "--out", tmp_path / "once")
    assert res.exit_code == 0, text
    assert sorted(p.name for p in (tmp_path / "once").iterdir())[0].startswith("dem_biaxial_")
    assert len(list((tmp_path / "once").iterdir())) == 4


def test_plot_a_folder_glob_skips_the_xdmf_data_files(tmp_path, make_fem):
    """`femdem plot results/*.h5` also matches fem_x.xdmf.h5 (ParaView's data beside a result):
    it is skipped, not refused as a foreign file."""
    from femdem_cli.io.xdmf import write_xdmf_for
    from femdem_cli.plots import plot_files

    fem = make_fem(tmp_path / "fem_a.h5", "CN-A", name="a")
    write_xdmf_for(fem)
    side = tmp_path / "fem_a.xdmf.h5"
    assert side.is_file()
    written = plot_files(sorted(tmp_path.glob("*.h5")), tmp_path / "figs")
    assert written and all(p.name.startswith("fem_a_") for p in written)
    assert not any("xdmf" in p.name for p in written)
