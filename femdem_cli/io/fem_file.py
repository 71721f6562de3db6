"""fem_<name>.h5 (kind ``fem_biaxial``, SPEC §11): written step by step, readable at any time.

Layout::

    /mesh/nodes (nn,2)  /mesh/elements (ne,8)  /mesh/gauss_points (ng,2)  /mesh/element_rev (ne) str
    /steps/{axial_strain, q_over_p, volumetric_strain, top_force, iterations, step_size, ED, EF,
            wall_time, dem_steps, step_cuts, material_time}            (k,)
    /fields/{displacement (k,nn,2), gp_stress (k,ng,2,2), gp_dev_strain (k,ng),
             gp_cn (k,ng), gp_localisation (k,ng)}
    /checkpoint/...   the state after the last converged step (overwritten each step)

Row 0 is the initial state. The file is flushed after every step, so a crash leaves every
converged step readable; root attributes ``status`` (running, completed, min_step_reached,
interrupted, error) and ``status_cause`` say how it ended. An XDMF sidecar
(fem_<name>.xdmf) lets ParaView open the mesh and nodal fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import append_rows, check_writable, open_result, write_provenance

KIND = "fem_biaxial"
STEP_KEYS = ("axial_strain", "q_over_p", "volumetric_strain", "top_force", "iterations",
             "step_size", "ED", "EF", "wall_time", "dem_steps", "step_cuts", "material_time")
FIELD_KEYS = ("displacement", "gp_stress", "gp_dev_strain", "gp_cn", "gp_localisation")
_STR = h5py.string_dtype("utf-8")


class FemWriter:
    """Creates the file, writes the mesh, appends one row per converged step."""

    def __init__(self, path: Path, config_text: str, *, nodes: np.ndarray, elements: np.ndarray,
                 gauss_points: np.ndarray, element_rev: np.ndarray, seed: int | None = None,
                 overwrite: bool = False):
        self.path = Path(path)
        check_writable(self.path, overwrite)
        self.f = h5py.File(self.path, "w")
        write_provenance(self.f, KIND, config_text, seed, status="running")
        self.f.attrs["status_cause"] = ""
        g = self.f.create_group("mesh")
        g["nodes"] = nodes
        g["elements"] = elements
        g["gauss_points"] = gauss_points
        g.create_dataset("element_rev", data=np.asarray(element_rev, dtype=object), dtype=_STR)
        self.f.create_group("steps")
        self.f.create_group("fields")
        self.f.flush()

    @classmethod
    def reopen(cls, path: Path, n_rows: int) -> "FemWriter":
        """Open an existing file to continue it, keeping its first ``n_rows`` rows."""
        self = cls.__new__(cls)
        self.path = Path(path)
        self.f = h5py.File(self.path, "a")
        for grp in ("steps", "fields"):
            for ds in self.f[grp].values():
                ds.resize(n_rows, axis=0)
        self.f.attrs["status"] = "running"
        self.f.attrs["status_cause"] = ""
        self.f.flush()
        return self

    def append(self, scalars: dict, fields: dict) -> None:
        for k in STEP_KEYS:
            append_rows(self.f["steps"], k, np.array([scalars[k]], dtype=float))
        for k in FIELD_KEYS:
            append_rows(self.f["fields"], k, np.asarray(fields[k], dtype=float)[None])
        self.f.flush()

    def checkpoint(self, arrays: dict) -> None:
        """Replace /checkpoint by the given arrays (keys may contain '/')."""
        if "checkpoint" in self.f:
            del self.f["checkpoint"]
        g = self.f.create_group("checkpoint")
        for k, v in arrays.items():
            g[k] = np.asarray(v)
        self.f.flush()

    def finish(self, status: str, cause: str = "", **attrs) -> None:
        self.f.attrs["status"] = status
        self.f.attrs["status_cause"] = cause
        for k, v in attrs.items():
            self.f.attrs[k] = v
        self.f.flush()

    def close(self) -> None:
        if self.f.id.valid:
            self.f.close()


@dataclass
class FemResult:
    path: Path
    status: str
    cause: str
    attrs: dict
    mesh: dict
    steps: dict
    fields: dict

    @property
    def n_steps(self) -> int:
        return len(self.steps["axial_strain"])


def read_fem(path: Path | str, fields: bool = True) -> FemResult:
    """Read a fem_biaxial file; InputError (one line) if it is missing, foreign or truncated."""
    path = Path(path)
    with open_result(path, KIND) as f:
        try:
            mesh = {k: f["mesh"][k][()] for k in ("nodes", "elements", "gauss_points")}
            mesh["element_rev"] = np.array([s.decode() if isinstance(s, bytes) else s
                                            for s in f["mesh/element_rev"][()]], dtype=object)
            steps = {k: f["steps"][k][()] for k in f["steps"]}
            flds = {k: f["fields"][k][()] for k in f["fields"]} if fields else {}
        except KeyError as exc:
            raise InputError(f"{path}: truncated fem_biaxial file, missing {exc}")
        lengths = {len(v) for v in steps.values()} | {len(v) for v in flds.values()}
        if "axial_strain" not in steps or len(lengths) != 1:
            raise InputError(f"{path}: truncated fem_biaxial file (steps and fields disagree)")
        attrs = dict(f.attrs)
        return FemResult(path, str(attrs.get("status")), str(attrs.get("status_cause", "")),
                         attrs, mesh, steps, flds)


def read_checkpoint(path: Path | str) -> dict:
    with open_result(path, KIND) as f:
        if "checkpoint" not in f:
            raise InputError(f"{path}: has no checkpoint to resume from")
        out = {}
        f["checkpoint"].visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
        return out


def write_xdmf(h5_path: Path, n_steps: int, n_nodes: int, n_elements: int) -> Path:
    """XDMF 3 sidecar: Quadrilateral_8 mesh + nodal displacement per step (as a temporal series)."""
    h5_path = Path(h5_path)
    name = h5_path.name
    grids = []
    for k in range(n_steps):
        grids.append(f"""      <Grid Name="step{k}" GridType="Uniform">
        <Time Value="{k}"/>
        <Topology TopologyType="Quadrilateral_8" NumberOfElements="{n_elements}">
          <DataItem Dimensions="{n_elements} 8" NumberType="Int" Precision="8" Format="HDF">{name}:/mesh/elements</DataItem>
        </Topology>
        <Geometry GeometryType="XY">
          <DataItem Dimensions="{n_nodes} 2" NumberType="Float" Precision="8" Format="HDF">{name}:/mesh/nodes</DataItem>
        </Geometry>
        <Attribute Name="displacement" AttributeType="Vector" Center="Node">
          <DataItem ItemType="HyperSlab" Dimensions="{n_nodes} 2" Type="HyperSlab">
            <DataItem Dimensions="3 3" Format="XML">{k} 0 0  1 1 1  1 {n_nodes} 2</DataItem>
            <DataItem Dimensions="{n_steps} {n_nodes} 2" NumberType="Float" Precision="8" Format="HDF">{name}:/fields/displacement</DataItem>
          </DataItem>
        </Attribute>
      </Grid>""")
    text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            '    <Grid Name="fem" GridType="Collection" CollectionType="Temporal">\n'
            + "\n".join(grids) + "\n    </Grid>\n  </Domain>\n</Xdmf>\n")
    out = h5_path.with_suffix(".xdmf")
    out.write_text(text)
    return out
