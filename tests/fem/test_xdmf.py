"""XDMF sidecar of a fem result: ParaView's default reader (Xdmf3) shows the mesh, the nodal
displacement, the element means and Gauss points of the Gauss-point fields, at times that are the
axial strains, and colours the specimen by each of them. The pvpython tests run ParaView itself
(the render test under xvfb-run without a display); the XML tests run everywhere."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import InputError
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh
from femdem_cli.io.fem_file import read_fem
from femdem_cli.io.xdmf import main, write_xdmf, write_xdmf_for, xdmf_paths

SMOKE = Path(__file__).resolve().parents[2] / "configs" / "smoke" / "fe_elastic.yaml"
GP_FIELDS = ("stress", "dev_strain", "cn", "localisation")
VTK_QUADRATIC_QUAD, VTK_POLY_VERTEX = 23, 2
# float64 written and read back unchanged; the slack covers only the order of the four-term sums
# of the element means
RTOL, ATOL = 1e-13, 1e-15


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A real run; rough platens make stress and deviatoric strain vary inside elements, so a
    wrong Gauss-point grouping of the element means shows."""
    cfg = load_config(SMOKE, FemBiaxialConfig, ["loading.platens=rough"])
    out = tmp_path_factory.mktemp("xdmf") / "fem_x.h5"
    run_fem_biaxial(cfg, out)
    res = read_fem(out)
    spread = res.fields["gp_dev_strain"][-1].reshape(-1, 4).std(axis=1)
    assert spread.max() > 1e-2 * np.abs(res.fields["gp_dev_strain"][-1]).max()
    mc = cfg.mesh
    mesh = rectangle_mesh(mc.width, mc.height, mc.nx, mc.ny)
    assert np.array_equal(mesh.nodes, res.mesh["nodes"])
    return out, res, mesh


def expected(res, mesh, k: int) -> dict:
    """What ParaView must show at row k, computed from the result file alone."""
    ne = len(res.mesh["elements"])
    u = res.fields["displacement"][k]
    gp = {n: res.fields["gp_" + n][k] for n in GP_FIELDS}
    gp["stress"] = np.pad(gp["stress"], ((0, 0), (0, 1), (0, 1))).reshape(-1, 9)
    x = mesh.nodes + u
    return {
        "mesh": {"displacement": np.column_stack([u, np.zeros(len(u))]),
                 **{n: a.reshape(ne, 4, *a.shape[1:]).mean(axis=1) for n, a in gp.items()}},
        "gauss_points": {"displacement": np.column_stack(
                             [gauss_point_coordinates(mesh, x) - res.mesh["gauss_points"],
                              np.zeros(4 * ne)]),
                         "element": np.repeat(np.arange(ne), 4), **gp},
        "warped": {"mesh": x, "gauss_points": gauss_point_coordinates(mesh, x)},
    }


def _close(actual, want, what):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), want, rtol=RTOL,
                               atol=ATOL * max(1.0, np.nanmax(np.abs(want), initial=0.0)),
                               equal_nan=True, err_msg=what)


# ---------------------------------------------------------------- the XML, without ParaView

def _hdf_items(xml: Path):
    root = ET.parse(xml).getroot()
    for item in root.iter("DataItem"):
        assert item.get("Format") == "HDF" and item.get("ItemType") is None, ET.tostring(item)
        ref, _, path = item.text.strip().partition(":")
        yield item, xml.parent / ref, path


def test_every_dataitem_names_an_existing_dataset_of_its_dimensions_and_type(result):
    out, res, _ = result
    xml, data = xdmf_paths(out)
    n = 0
    for item, file, path in _hdf_items(xml):
        assert file == data
        with h5py.File(file) as f:
            assert path in f, path
            ds = f[path]
            assert ds.shape == tuple(map(int, item.get("Dimensions").split())), path
            assert ds.dtype.kind == {"Int": "i", "Float": "f"}[item.get("NumberType")], path
            assert ds.dtype.itemsize == int(item.get("Precision")), path
        n += 1
    k = res.n_steps
    assert n == k * (2 + 5) + k * (2 + 6)     # per row: topology, geometry + 5 or 6 attributes


def test_grids_times_counts_and_values_in_the_xml(result):
    out, res, mesh = result
    xml, data = xdmf_paths(out)
    root = ET.parse(xml).getroot()
    collections = root.find("Domain").findall("Grid")
    assert [c.get("Name") for c in collections] == ["mesh", "gauss_points"]
    ne, ng = len(res.mesh["elements"]), len(res.mesh["gauss_points"])
    with h5py.File(data) as f:
        for c in collections:
            grids = c.findall("Grid")
            assert c.get("CollectionType") == "Temporal" and len(grids) == res.n_steps
            times = [float(g.find("Time").get("Value")) for g in grids]
            np.testing.assert_array_equal(times, res.steps["axial_strain"])
            for k in (1, res.n_steps - 1):
                g, want = grids[k], expected(res, mesh, k)[c.get("Name")]
                topo = g.find("Topology")
                assert int(topo.get("NumberOfElements")) == (ne if c.get("Name") == "mesh" else ng)
                for a in g.findall("Attribute"):
                    ref, _, path = a.find("DataItem").text.partition(":")
                    _close(f[path][()], want[a.get("Name")], f"{c.get('Name')} {a.get('Name')} row {k}")
        assert np.array_equal(f["mesh/elements"][()], res.mesh["elements"])


def test_every_grid_has_every_field_as_a_cell_array(result):
    """ParaView (5.11, Xdmf3) colours the composite of the two grids by a cell field only when
    every block has it as a cell array (see the render test): so each grid of each row has
    all of GP_FIELDS, Center="Cell", and a name is Cell everywhere or Node everywhere."""
    out, res, _ = result
    grids = [g for c in ET.parse(xdmf_paths(out)[0]).getroot().find("Domain").findall("Grid")
             for g in c.findall("Grid")]
    assert len(grids) == 2 * res.n_steps
    centres: dict[str, set[str]] = {}
    for g in grids:
        cells = {a.get("Name") for a in g.findall("Attribute") if a.get("Center") == "Cell"}
        assert cells == set(GP_FIELDS), g.get("Name")
        for a in g.findall("Attribute"):
            centres.setdefault(a.get("Name"), set()).add(a.get("Center"))
    assert {n: c for n, c in centres.items() if len(c) > 1} == {}


def test_sidecar_regenerated_for_an_existing_result_is_the_runs_own(result, tmp_path):
    out, _, _ = result
    copy = tmp_path / "fem_x.h5"
    shutil.copy(out, copy)
    assert write_xdmf_for(copy) == copy.with_suffix(".xdmf")
    assert copy.with_suffix(".xdmf").read_text() == out.with_suffix(".xdmf").read_text()
    with h5py.File(xdmf_paths(out)[1]) as a, h5py.File(xdmf_paths(copy)[1]) as b:
        names = []
        a.visit(names.append)
        for n in names:
            if isinstance(a[n], h5py.Dataset):
                assert np.array_equal(a[n][()], b[n][()], equal_nan=True), n
    assert not list(tmp_path.glob("*.tmp"))


def test_regenerating_needs_a_fem_result(tmp_path, capsys):
    with pytest.raises(InputError, match="not found"):
        write_xdmf_for(tmp_path / "missing.h5")
    assert main([str(tmp_path / "missing.h5")]) == 2
    assert "missing.h5: file not found" in capsys.readouterr().err


def test_strains_that_do_not_increase_give_row_times_and_say_so(result, tmp_path):
    _, res, _ = result
    rows = {**res.steps, **res.fields}
    rows["axial_strain"] = res.steps["axial_strain"].copy()
    rows["axial_strain"][2] = rows["axial_strain"][1]      # ParaView would merge these two
    xml = write_xdmf(tmp_path / "r.xdmf", tmp_path / "r.xdmf.h5", res.mesh, rows)
    root = ET.parse(xml).getroot()
    for c in root.find("Domain").findall("Grid"):
        times = [float(g.find("Time").get("Value")) for g in c.findall("Grid")]
        assert times == list(range(res.n_steps))
    assert "row index" in root.find("Domain/Information").get("Value")


def test_data_file_name_keeps_xdmf_separators_out():
    assert xdmf_paths(Path("d/fem_a:b|c.h5")) == (Path("d/fem_a:b|c.xdmf"),
                                                  Path("d/fem_a_b_c.xdmf.h5"))


# ---------------------------------------------------------------- ParaView's own reader

PVPYTHON = shutil.which("pvpython")

PROBE = r"""
import json, sys
from paraview.simple import OpenDataFile, UpdatePipeline, WarpByVector
from vtkmodules.util.numpy_support import vtk_to_numpy

def leaves(obj):
    it = obj.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        yield it.GetCurrentDataObject()
        it.GoToNextItem()

def arrays(data):
    return {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i)).tolist()
            for i in range(data.GetNumberOfArrays())}

reader = OpenDataFile(sys.argv[1])                  # the reader the GUI's File > Open picks
times = list(reader.TimestepValues)
warp = WarpByVector(Input=reader, Vectors=["POINTS", "displacement"])
report = {"reader": reader.GetXMLName(), "times": times, "rows": {}}
for k in map(int, sys.argv[2:]):
    UpdatePipeline(time=times[k], proxy=warp)
    grids = []
    for g in leaves(reader.GetClientSideObject().GetOutputDataObject(0)):
        grids.append({"cell_type": g.GetCellType(0), "n_cells": g.GetNumberOfCells(),
                      "points": vtk_to_numpy(g.GetPoints().GetData()).tolist(),
                      "cells": [[g.GetCell(c).GetPointId(i) for i in range(g.GetCell(c).GetNumberOfPoints())]
                                for c in range(g.GetNumberOfCells())],
                      "point_data": arrays(g.GetPointData()), "cell_data": arrays(g.GetCellData())})
    warped = [vtk_to_numpy(g.GetPoints().GetData()).tolist()
              for g in leaves(warp.GetClientSideObject().GetOutputDataObject(0))]
    report["rows"][k] = {"grids": grids, "warped": warped}
print("PROBE " + json.dumps(report))
"""


@pytest.mark.skipif(PVPYTHON is None, reason="pvpython not found: install ParaView to run this "
                    "test (Debian/Ubuntu, as root: apt-get update && apt-get install -y paraview)")
def test_paraview_default_reader_shows_fields_times_and_warps(result, tmp_path):
    out, res, mesh = result
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    rows = (1, res.n_steps - 1)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run = subprocess.run([PVPYTHON, str(script), str(xdmf_paths(out)[0]), *map(str, rows)],
                         capture_output=True, text=True, timeout=300, env=env)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("PROBE ")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    assert "Skipping unrecognized array type" not in run.stdout + run.stderr
    report = json.loads(lines[-1][len("PROBE "):])

    assert report["reader"].startswith("Xdmf3Reader"), report["reader"]
    np.testing.assert_array_equal(report["times"], res.steps["axial_strain"])
    ne, ng = len(res.mesh["elements"]), len(res.mesh["gauss_points"])
    for k in rows:
        got, want = report["rows"][str(k)], expected(res, mesh, k)
        by_type = {g["cell_type"]: g for g in got["grids"]}
        assert sorted(by_type) == [VTK_POLY_VERTEX, VTK_QUADRATIC_QUAD]
        quad, pts = by_type[VTK_QUADRATIC_QUAD], by_type[VTK_POLY_VERTEX]

        assert quad["n_cells"] == ne and pts["n_cells"] == ng
        assert np.array_equal(quad["cells"], res.mesh["elements"])          # Q8 order = VTK's
        assert np.array_equal(pts["cells"], np.arange(ng)[:, None])
        _close(np.asarray(quad["points"])[:, :2], res.mesh["nodes"], "nodes")
        _close(np.asarray(pts["points"])[:, :2], res.mesh["gauss_points"], "Gauss points")
        assert sorted(quad["point_data"]) == ["displacement"]
        assert sorted(quad["cell_data"]) == sorted(GP_FIELDS)
        assert sorted(pts["point_data"]) == ["displacement", "element"]
        assert sorted(pts["cell_data"]) == sorted(GP_FIELDS)
        for name, a in want["mesh"].items():
            data = quad["point_data"] if name == "displacement" else quad["cell_data"]
            _close(data[name], a, f"mesh {name} row {k}")
        for name, a in want["gauss_points"].items():
            data = pts["cell_data"] if name in GP_FIELDS else pts["point_data"]
            _close(data[name], a, f"Gauss points {name} row {k}")

        # Warp By Vector on the reader: the mesh and its Gauss points move together
        i_quad = got["grids"].index(quad)
        warped = {"mesh": np.asarray(got["warped"][i_quad]),
                  "gauss_points": np.asarray(got["warped"][1 - i_quad])}
        for name, x in want["warped"].items():
            np.testing.assert_allclose(warped[name][:, :2], x, rtol=0, atol=1e-12, err_msg=name)
            assert np.all(warped[name][:, 2] == 0)


RENDER = r"""
import json, os, sys
from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetAnimationScene, OpenDataFile,
                             Render, ResetCamera, SaveScreenshot, Show)

path, out, fields = sys.argv[1], sys.argv[2], sys.argv[3:]
reader = OpenDataFile(path)                          # the reader the GUI's File > Open picks
view = GetActiveViewOrCreate("RenderView")
view.OrientationAxesVisibility = 0
view.Background = [1.0, 1.0, 1.0]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
shown = Show(reader, view)                           # both grids, as the GUI shows them
scene = GetAnimationScene()
scene.UpdateAnimationUsingDataTimeSteps()
last = list(reader.TimestepValues)[-1]
scene.AnimationTime = last
view.ViewTime = last
ResetCamera(view)
for name in fields:
    ColorBy(shown, ("CELLS", name, "Magnitude") if name == "stress" else ("CELLS", name))
    shown.RescaleTransferFunctionToDataRange(False, True)
    shown.SetScalarBarVisibility(view, False)
    Render(view)
    SaveScreenshot(os.path.join(out, name + ".png"), view, ImageResolution=[400, 600])
print("RENDERED " + json.dumps(fields), flush=True)
os._exit(0)   # (ParaView 5.11 under Xvfb aborted in its own teardown, after the work)
"""


def _render(xml: Path, folder: Path, fields) -> dict:
    """PNG of the last row coloured by each cell field, as pvpython renders File > Open."""
    folder.mkdir(exist_ok=True)
    script = folder / "render.py"
    script.write_text(RENDER)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    cmd = [PVPYTHON, str(script), str(xml), str(folder), *fields]
    if not env.get("DISPLAY"):
        cmd = [XVFB, "-a"] + cmd
    for _ in range(2):  # once more after a crash: seen once in 8 runs, an Xvfb started by
        #                 xvfb-run -a while the last one was closing
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
        if run.returncode == 0 and "RENDERED" in run.stdout:
            break
    assert run.returncode == 0 and "RENDERED" in run.stdout, run.stdout[-3000:] + run.stderr[-3000:]
    import matplotlib.image as mpimg

    return {n: mpimg.imread(folder / f"{n}.png")[..., :3] for n in fields}


def _colours(image: np.ndarray) -> tuple[int, int, float]:
    """Specimen pixels (not the white background), the distinct colours among its coloured
    pixels (channel spread > 0.15, quantised to 1/8), and the largest channel spread. ParaView's
    grey (no colouring) has a spread of 0.04; its Cool to Warm map 0.5 at the ends."""
    px = image[np.any(image < 0.97, axis=-1)]
    spread = px.max(axis=1) - px.min(axis=1)
    distinct = len(np.unique(np.round(px[spread > 0.15] * 8).astype(int), axis=0))
    return len(px), distinct, float(spread.max(initial=0.0))


XVFB = shutil.which("xvfb-run")


@pytest.mark.skipif(PVPYTHON is None or (XVFB is None and not os.environ.get("DISPLAY")),
                    reason="pvpython (and, without a display, xvfb-run) not found: install "
                    "ParaView to run this test (Debian/Ubuntu, as root: apt-get update && "
                    "apt-get install -y paraview xvfb)")
def test_paraview_colours_the_specimen_by_each_cell_field(result, tmp_path):
    """File > Open, last row, coloured by each cell field: the specimen shows the field's
    variation in colour, not ParaView's grey. The control, the sidecar as it was written before
    (the Gauss points' values as point arrays of the same names), renders grey with the same
    measure: the check can fail."""
    out, res, _ = result
    means = {n: res.fields["gp_" + n][-1].reshape(len(res.mesh["elements"]), 4, -1).mean(axis=1)
             for n in GP_FIELDS}
    size = {n: np.linalg.norm(a, axis=1) for n, a in means.items()}
    varies = {n for n, v in size.items() if np.all(np.isfinite(v)) and np.ptp(v) > 1e-9 * v.max()}
    assert {"dev_strain", "stress"} <= varies    # rough platens (cn: NaN without an REV; the
    #                                              elastic localisation measure is uniform)
    images = _render(xdmf_paths(out)[0], tmp_path / "now", sorted(GP_FIELDS))
    for name in sorted(GP_FIELDS):
        n_px, distinct, spread = _colours(images[name])
        assert n_px > 0.1 * 400 * 600, name                        # the specimen is in view
        if name in varies:
            assert spread > 0.3 and distinct >= 8, (name, distinct, spread)
    # the control: Gauss-point fields as point arrays, the layout of the bug report
    xml = xdmf_paths(out)[0]
    text = xml.read_text()
    cut = text.index('<Grid Name="gauss_points"')
    old = tmp_path / xml.name
    old.write_text(text[:cut] + text[cut:].replace('Center="Cell"', 'Center="Node"'))
    shutil.copy(xdmf_paths(out)[1], tmp_path / xdmf_paths(out)[1].name)
    grey = _render(old, tmp_path / "before", ["dev_strain"])["dev_strain"]
    n_px, distinct, spread = _colours(grey)
    assert n_px > 0.1 * 400 * 600 and distinct == 0 and spread < 0.1, (distinct, spread)
