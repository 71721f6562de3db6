"""One fem_biaxial file read into a record: its result and what its stored config says of it
(name, REV labels, material, pattern and its [strong, weak] roles, time-integration scheme), and
the REV file it read (:mod:`.rev_source`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from femdem_cli.analysis.labels import ordered
from femdem_cli.analysis.rev_source import recorded
from femdem_cli.io.fem_file import FemResult, read_fem


@dataclass
class FemRun:
    result: FemResult
    stem: str
    name: str          # the stored config's name (else the stem)
    labels: list       # distinct element labels, paper order first
    material: str
    pattern: str
    roles: list        # the config's pattern.labels ([strong, weak] for two-REV patterns)
    scheme: str        # fem.scheme: implicit (the default) or explicit
    path: Path | None = None
    revs: str | None = None   # content hash of the REV file it read (None: not recorded)

    @property
    def homogeneous(self) -> bool:
        return len(self.labels) == 1

    @property
    def source(self) -> tuple[Path | None, str | None]:
        """(path, REV file hash): what :class:`.rev_source.Pairing` judges."""
        return self.path, self.revs


def stored_config(result: FemResult) -> dict:
    """The run's config as its file stores it ({} when unreadable)."""
    try:
        cfg = yaml.safe_load(str(result.attrs.get("config", ""))) or {}
        return cfg if isinstance(cfg, dict) else {}
    except yaml.YAMLError:
        return {}


def fem_run(path: Path, stem: str) -> FemRun:
    result = read_fem(path)
    cfg = stored_config(result)
    labels = ordered({str(lab) for lab in result.mesh["element_rev"]})
    material = str((cfg.get("material") or {}).get("kind", "dem"))
    pat = cfg.get("pattern") or {}
    pattern = str(pat.get("kind", "homogeneous" if len(labels) == 1 else "map"))
    roles = [str(lab) for lab in pat.get("labels") or []]
    scheme = str((cfg.get("fem") or {}).get("scheme", "implicit"))
    return FemRun(result, stem, str(cfg.get("name") or stem), labels, material, pattern, roles,
                  scheme, Path(path), recorded(result.attrs))


def mesh_key(run: FemRun) -> tuple:
    """What makes two runs' meshes one: the node array's shape and coordinates (to 1e-9 of the
    specimen's size, so a mesh written again keys the same) and the element connectivity."""
    mesh = run.result.mesh
    nodes = np.asarray(mesh["nodes"], float)
    size = float(np.ptp(nodes)) or 1.0
    return (nodes.shape, np.round(nodes / size, 9).tobytes(),
            np.asarray(mesh["elements"]).tobytes())


def n_elements(run: FemRun) -> int:
    return len(run.result.mesh["elements"])


def curves(run: FemRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ε_a, q/σ0 and ε_v of the run's rows, shape (n_rows,) each."""
    s = run.result.steps
    return (np.asarray(s["axial_strain"], float), np.asarray(s["q_over_p"], float),
            np.asarray(s["volumetric_strain"], float))
