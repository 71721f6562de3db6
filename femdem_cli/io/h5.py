"""HDF5 datastore basics, schema ``femdem/1``: provenance, safe creation, checked opening.

One file per calculation. Every file's root carries ``schema``, ``kind``, version, git commit,
package versions, command line, the resolved config (YAML), seed, ``status`` and
``sign_convention``. Readers call :func:`open_result` which checks schema and kind and turns a
missing, truncated or foreign file into a one-line :class:`InputError`.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np

from femdem_cli import __version__
from femdem_cli.errors import InputError

SCHEMA = "femdem/1"
KINDS = ("revs", "selected", "dem_biaxial", "fem_biaxial", "sweep")


def _git_commit() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _package_versions() -> str:
    names = ["numpy", "numba", "scipy", "h5py", "pydantic", "pyyaml"]
    parts = []
    for n in names:
        try:
            parts.append(f"{n}={metadata.version(n)}")
        except metadata.PackageNotFoundError:
            pass
    return " ".join(parts)


def write_provenance(f: h5py.File, kind: str, config_text: str = "", seed: int | None = None,
                     status: str = "running") -> None:
    if kind not in KINDS:
        raise ValueError(f"unknown result kind {kind!r}")
    a = f.attrs
    a["schema"] = SCHEMA
    a["kind"] = kind
    a["version"] = __version__
    a["git_commit"] = _git_commit()
    a["package_versions"] = _package_versions()
    a["command_line"] = " ".join(sys.argv)
    a["config"] = config_text
    a["seed"] = -1 if seed is None else int(seed)
    a["status"] = status
    a["sign_convention"] = "tension_positive"


def check_writable(path: Path, overwrite: bool) -> None:
    """Refuse to replace an existing result unless asked to (before any work is done)."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise InputError(f"{path}: already exists; pass --overwrite to replace it")
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)


@contextlib.contextmanager
def atomic_result(path: Path, kind: str, config_text: str = "", seed: int | None = None,
                  overwrite: bool = False):
    """Write a whole result file under a temporary name and rename it into place at the end.

    An existing file is never touched until the new one is complete, so a crash or Ctrl-C
    loses nothing that was already there.
    """
    path = Path(path)
    check_writable(path, overwrite)
    tmp = path.with_name(path.name + ".part")
    f = h5py.File(tmp, "w")
    try:
        write_provenance(f, kind, config_text, seed)
        yield f
        f.close()
        os.replace(tmp, path)
    finally:
        if f.id.valid:
            f.close()
        if tmp.exists():
            tmp.unlink()


def open_result(path: Path | str, kinds: str | tuple[str, ...], mode: str = "r") -> h5py.File:
    """Open a result file and check that it is a femdem file of one of ``kinds``."""
    path = Path(path)
    kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    if not path.exists():
        raise InputError(f"{path}: file not found")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise InputError(f"{path}: not a readable HDF5 file (truncated or corrupt?): "
                         f"{str(exc).splitlines()[0]}")
    schema = f.attrs.get("schema")
    kind = f.attrs.get("kind")
    if schema != SCHEMA:
        f.close()
        raise InputError(f"{path}: not a femdem result file (schema {schema!r}, expected {SCHEMA!r})")
    if kind not in kinds:
        f.close()
        raise InputError(f"{path}: is a {kind!r} file, expected {' or '.join(map(repr, kinds))}")
    return f


def append_rows(group: h5py.Group, name: str, rows: np.ndarray) -> None:
    """Append rows along axis 0 to a resizable dataset, creating it on first use."""
    rows = np.asarray(rows)
    if name not in group:
        group.create_dataset(name, data=rows, maxshape=(None,) + rows.shape[1:],
                             chunks=True)
        return
    ds = group[name]
    n = ds.shape[0]
    ds.resize(n + rows.shape[0], axis=0)
    ds[n:] = rows
