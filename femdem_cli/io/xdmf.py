"""XDMF 3 sidecar of a fem_<name>.h5 that ParaView's default reader (Xdmf3) shows with its fields.

Two files beside the result, written from the result's rows (``write_xdmf``, at the end of a
run; ``write_xdmf_for`` or ``python -m femdem_cli.io.xdmf RESULT`` for an existing result)::

    fem_<name>.xdmf       the XML: a Domain with two temporal collections, "mesh" and
                          "gauss_points", one grid per row, Time = /steps/axial_strain
    fem_<name>.xdmf.h5    its heavy data, plain per-row datasets (below)

Why a second HDF5 file: Xdmf3 skips HyperSlab DataItems into the result's (k, ...) arrays
("Skipping unrecognized array type"), element means and 3-component vectors do not exist in the
result, and the result is rewritten whole after every step, so only whole named datasets are
safe to point at. The data file holds::

    /mesh/{nodes (nn,2), elements (ne,8), gauss_points (ng,2), gauss_cells (ng,), gauss_element (ng,)}
    /time (k,)
    /rows/<k>/mesh/{displacement (nn,3), stress (ne,9), dev_strain, cn, localisation (ne,)}
    /rows/<k>/gauss_points/{displacement (ng,3), stress (ng,9), dev_strain, cn, localisation (ng,)}

Every field is a cell array of both grids, under one name (``stress, dev_strain, cn,
localisation``): the mesh's cells hold the element means, the Gauss-point grid's cells (one
vertex each) the Gauss points' own values. ParaView 5.11 (Xdmf3 reader, measured with pvpython)
colours a composite of the two grids by a cell array only when every block has it as one:
with the Gauss points' values as point arrays of the same names, or under other names, or with
no arrays at all, the whole specimen was drawn grey (tests/fem/test_xdmf.py renders it).
``displacement`` is a point array of both, so one "Warp By Vector" moves both.

Mesh grid: Quadrilateral_8 at the reference positions, nodal displacement, and cell data that
are the means of each element's four Gauss points (g = 4e + k). Gauss-point grid: Polyvertex at
the reference Gauss-point positions (cell g is Gauss point g) with the Gauss points' values as
cell data, carrying the Q8-interpolated displacement, so one "Warp By
Vector" on the reader moves both grids into the deformed configuration together (a warped
Gauss point lands exactly on the deformed element's Gauss point). Vectors have z = 0 and
tensors are 3 × 3 with a zero z row and column (σzz is not part of the result): ParaView warps
and glyphs only 3-component vectors. Stress is tension positive, as in the result. Times are the
axial strain of each row; rows whose strains do not increase strictly (ParaView would merge
them) get the row index as time instead, and the XML says so in an Information element.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Mapping
from xml.sax.saxutils import escape, quoteattr

import h5py
import numpy as np

from femdem_cli.errors import InputError
from femdem_cli.io.disk import DiskFull, is_full, unlink, write_bytes
from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.quadrature import gauss_square
from femdem_cli.io.fem_file import read_fem

GP_FIELDS = ("stress", "dev_strain", "cn", "localisation")   # result names without "gp_"
# with the second-gradient regularisation (fem/second_gradient.py): the relaxed gradient v as a
# tensor, |v − ∇u|, and the double stress's norm |τ| (a third-order tensor has no XDMF
# attribute type ParaView shows; the result file holds its 8 components)
SG_FIELDS = ("sg_v", "sg_misfit", "sg_tau_norm")
_TENSORS = ("stress", "sg_v")


def _fields_of(rows: Mapping) -> tuple:
    """The Gauss-point fields a sidecar shows: GP_FIELDS, and SG_FIELDS when the rows have them."""
    return GP_FIELDS + (SG_FIELDS if len(rows.get("gp_sg_v", ())) else ())


def _gp_array(rows: Mapping, name: str, k: int) -> np.ndarray:
    if name == "sg_tau_norm":
        t = np.asarray(rows["gp_sg_tau"][k], dtype=float)
        return np.sqrt(np.sum(t.reshape(len(t), -1) ** 2, axis=1))
    a = np.asarray(rows["gp_" + name][k], dtype=float)
    return _tensor9(a) if name in _TENSORS else a


def xdmf_paths(result: Path | str) -> tuple[Path, Path]:
    """The sidecar XML and data file of a result. Xdmf3 splits a data reference at its first
    ':' and at '|', so those characters are kept out of the data file's name."""
    result = Path(result)
    stem = result.stem.replace(":", "_").replace("|", "_")
    return result.with_suffix(".xdmf"), result.with_name(stem + ".xdmf.h5")


def write_xdmf(out: Path | str, data_out: Path | str, mesh: Mapping, rows: Mapping,
               data_name: str | None = None) -> Path:
    """Write the data file ``data_out`` and the XML ``out`` that refers to it as ``data_name``
    (its final name beside ``out``; default its own name). ``mesh``: nodes, elements,
    gauss_points; ``rows``: axial_strain (k,) and the result's fields, one entry per row."""
    nodes = np.asarray(mesh["nodes"], dtype=float)
    elements = np.asarray(mesh["elements"], dtype=np.int64)
    gauss = np.asarray(mesh["gauss_points"], dtype=float)
    strain = np.asarray(rows["axial_strain"], dtype=float)
    n_rows, ne, ng = len(strain), len(elements), len(gauss)
    if ng != 4 * ne:
        raise ValueError(f"{ng} Gauss points for {ne} elements; expected 4 per element")
    increasing = n_rows < 2 or bool(np.all(np.diff(strain) > 0))
    times = strain if increasing else np.arange(n_rows, dtype=float)
    _write_data(data_out, nodes, elements, gauss, times, rows)

    ref = escape(data_name or Path(data_out).name)
    fields = _fields_of(rows)
    mesh_grids, gp_grids = [], []
    for k in range(n_rows):
        t = f'<Time Value="{float(times[k]) + 0.0!r}"/>'     # + 0.0: no "-0.0"
        mesh_grids.append(_grid(
            f"mesh_{k}", t,
            _item("Topology", f'TopologyType="Quadrilateral_8" NumberOfElements="{ne}"',
                  ref, "/mesh/elements", (ne, 8), "Int"),
            _item("Geometry", 'GeometryType="XY"', ref, "/mesh/nodes", (len(nodes), 2)),
            [_attr("displacement", "Vector", "Node", ref, f"/rows/{k}/mesh/displacement",
                   (len(nodes), 3))]
            + [_field(n, "Cell", ref, f"/rows/{k}/mesh/{n}", ne) for n in fields]))
        gp_grids.append(_grid(
            f"gauss_points_{k}", t,
            _item("Topology", f'TopologyType="Polyvertex" NumberOfElements="{ng}" '
                  'NodesPerElement="1"', ref, "/mesh/gauss_cells", (ng,), "Int"),
            _item("Geometry", 'GeometryType="XY"', ref, "/mesh/gauss_points", (ng, 2)),
            [_attr("element", "Scalar", "Node", ref, "/mesh/gauss_element", (ng,), "Int"),
             _attr("displacement", "Vector", "Node", ref,
                   f"/rows/{k}/gauss_points/displacement", (ng, 3))]
            + [_field(n, "Cell", ref, f"/rows/{k}/gauss_points/{n}", ng) for n in fields]))
    note = ("Time is the axial strain of each row" if increasing else
            "Time is the row index (the axial strains of the rows do not increase strictly)")
    text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            f'    <Information Name="time" Value={quoteattr(note)}/>\n'
            + _collection("mesh", mesh_grids) + _collection("gauss_points", gp_grids)
            + "  </Domain>\n</Xdmf>\n")
    write_bytes(out, text.encode())
    return Path(out)


def _write_data(path, nodes, elements, gauss, times, rows) -> None:
    """The heavy data: mesh, times and, per row, the arrays each grid shows. Built in memory
    and written whole (``io/disk.py``: a full disk is one clean error, no partial file)."""
    ne, ng = len(elements), len(gauss)
    fields = _fields_of(rows)
    interp = q8.shape(gauss_square(2)[0])                        # (4, 8): N_a at Gauss point k
    f = h5py.File(str(path), "w", driver="core", backing_store=False)
    try:
        f.attrs["describes"] = "XDMF heavy data derived from the fem_biaxial result beside it"
        m = f.create_group("mesh")
        m["nodes"], m["elements"], m["gauss_points"] = nodes, elements, gauss
        m["gauss_cells"] = np.arange(ng, dtype=np.int64)
        m["gauss_element"] = np.repeat(np.arange(ne, dtype=np.int64), 4)
        f["time"] = times
        for k in range(len(times)):
            u = np.asarray(rows["displacement"][k], dtype=float)                  # (nn, 2)
            u_gp = np.einsum("ka,eai->eki", interp, u[elements]).reshape(ng, 2)
            gp = {"displacement": _vec3(u_gp)}
            for name in fields:
                gp[name] = _gp_array(rows, name, k)
            cells = {name: gp[name].reshape(ne, 4, *gp[name].shape[1:]).mean(axis=1)
                     for name in fields}
            g = f.create_group(f"rows/{k}")
            for grid, arrays in (("mesh", {"displacement": _vec3(u), **cells}),
                                 ("gauss_points", gp)):
                for name, a in arrays.items():
                    g[f"{grid}/{name}"] = a
        f.flush()
        image = f.id.get_file_image()
    finally:
        f.close()
    write_bytes(path, image)


def write_xdmf_for(result: Path | str) -> Path:
    """(Re)write the sidecar of an existing fem_biaxial result, finished or not, beside it;
    each file is written under a temporary name and renamed into place. Returns the XML."""
    res = read_fem(result)
    xml, data = xdmf_paths(result)
    tmp_xml, tmp_data = (p.with_name(p.name + ".tmp") for p in (xml, data))
    try:
        write_xdmf(tmp_xml, tmp_data, res.mesh, {**res.steps, **res.fields}, data.name)
    except OSError as exc:
        unlink(tmp_data)
        raise InputError(f"{xml}: cannot write the XDMF sidecar: {exc.strerror or exc}") from None
    os.replace(tmp_data, data)
    os.replace(tmp_xml, xml)
    return xml


def sidecar_failed(exc: OSError, xml: Path, result: Path, replaced: bool) -> OSError:
    """The one-line error of a sidecar that could not be written for ``result``: a
    :class:`~femdem_cli.io.disk.DiskFull` on a full disk. ``replaced``: the result was a
    replacement, removed with it (the old result and its sidecar stand); else the result is
    complete without it, and this module writes it later."""
    full_disk = is_full(exc)
    why = "no space left on its disk" if full_disk else (exc.strerror or str(exc))
    message = f"{xml}: cannot write the ParaView sidecar of {result.name} ({why})"
    kept = (f"the unfinished replacement is removed: {result} and its side files are as they "
            "were" if replaced else
            f"{result} is complete without it: free some space, then write it with "
            f"`python -m femdem_cli.io.xdmf {result}`")
    if full_disk:
        return DiskFull(message, kept=kept)
    return OSError(f"{message}; {kept}")


def _vec3(a: np.ndarray) -> np.ndarray:
    return np.column_stack([a, np.zeros(len(a))])


def _tensor9(s: np.ndarray) -> np.ndarray:
    t = np.zeros((len(s), 3, 3))
    t[:, :2, :2] = s
    return t.reshape(len(s), 9)


def _field(name: str, center: str, ref: str, path: str, n: int) -> str:
    if name in _TENSORS:
        return _attr(name, "Tensor", center, ref, path, (n, 9))
    return _attr(name, "Scalar", center, ref, path, (n,))


def _dataitem(ref: str, path: str, shape: tuple, number: str = "Float") -> str:
    dims = " ".join(map(str, shape))
    return (f'<DataItem Dimensions="{dims}" NumberType="{number}" Precision="8" '
            f'Format="HDF">{ref}:{path}</DataItem>')


def _item(tag: str, attrs: str, ref: str, path: str, shape: tuple, number: str = "Float") -> str:
    return f"<{tag} {attrs}>\n          {_dataitem(ref, path, shape, number)}\n        </{tag}>"


def _attr(name: str, kind: str, center: str, ref: str, path: str, shape: tuple,
          number: str = "Float") -> str:
    return _item("Attribute", f'Name="{name}" AttributeType="{kind}" Center="{center}"',
                 ref, path, shape, number)


def _grid(name: str, time: str, topology: str, geometry: str, attributes: list[str]) -> str:
    body = "\n        ".join([time, topology, geometry, *attributes])
    return f'      <Grid Name="{name}" GridType="Uniform">\n        {body}\n      </Grid>\n'


def _collection(name: str, grids: list[str]) -> str:
    return (f'    <Grid Name="{name}" GridType="Collection" CollectionType="Temporal">\n'
            + "".join(grids) + "    </Grid>\n")


def main(argv: list[str]) -> int:
    """``python -m femdem_cli.io.xdmf RESULT...``: rewrite the sidecar of each result."""
    if not argv:
        print("usage: python -m femdem_cli.io.xdmf fem_<name>.h5 ...", file=sys.stderr)
        return 2
    for path in argv:
        try:
            print(write_xdmf_for(path))
        except InputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
