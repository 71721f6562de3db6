"""HDF5 datastore basics, schema ``femdem/1``: the format, provenance, checked opening.

One file per calculation. Every file's root carries ``schema``, ``kind``, version, git commit,
package versions, command line, the resolved config (YAML), seed, ``status`` and
``sign_convention``. Readers call :func:`open_result` which checks schema and kind and turns a
missing, truncated or foreign file into a one-line :class:`InputError`. The schema's names are
in :mod:`~femdem_cli.io.schema`; where and how safely a result is written (a whole file at
once: ``outputs.atomic_result``) in :mod:`~femdem_cli.io.outputs`.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import zlib
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np

from femdem_cli import __version__
from femdem_cli.errors import InputError
from femdem_cli.io import validate
from femdem_cli.io.disk import is_full, write_bytes
from femdem_cli.io.inputs import check_input_file
from femdem_cli.io.locks import describe, holder
from femdem_cli.io.schema import RESULT_KINDS, SCHEMA, VERIFIED_KINDS, identity
from femdem_cli.status import Status

# HDF5 1.8 format: checksummed superblock and object headers (so a damaged attribute is an
# error, not a wrong value), and, unlike the 1.10 format, no "open for writing" flag that would
# make a file whose writer was killed unopenable (resume needs to reopen it). Data: see dataset()
LIBVER = ("v108", "v108")


def create(path: Path | str) -> h5py.File:
    """A new result file (truncating ``path``) in the checksummed format."""
    return h5py.File(path, "w", libver=LIBVER)


def create_in_memory(path: Path | str) -> h5py.File:
    """A new file of the same format built in memory (``path`` names it in HDF5's messages,
    nothing is written there): :func:`save` puts it on the disk whole, where a full disk is a
    clean error (``io/disk.py``). Its bytes are those :func:`create` would have written."""
    return h5py.File(str(path), "w", libver=LIBVER, driver="core", backing_store=False)


def save(f: h5py.File, path: Path | str) -> None:
    """Close the in-memory file ``f`` and write its bytes to ``path`` (flushed; on failure no
    ``path`` is left; a full disk is a :class:`~femdem_cli.io.disk.DiskFull` naming it)."""
    try:
        f.flush()
        image = f.id.get_file_image()
    finally:
        f.close()
    write_bytes(path, image)


CRC = "crc32"  # attribute of a dataset: zlib.crc32 of its bytes as written


def _crc(data: np.ndarray) -> int:
    return zlib.crc32(np.ascontiguousarray(data).tobytes())


def dataset(parent: h5py.Group, name: str, data, **kw) -> h5py.Dataset:
    """A dataset with the CRC-32 of its bytes as an attribute, so flipped bytes in its data are
    found on reading (:func:`verify`) instead of reading as other numbers. (HDF5's own Fletcher-32
    filter needs chunked storage, which costs about 2 KB of index per small dataset in the
    1.8 format: four times the size of a REV; the attribute sits in the checksummed header.)"""
    data = np.asarray(data)
    ds = parent.create_dataset(name, data=data, **kw)
    if data.dtype.kind != "O":
        ds.attrs[CRC] = np.uint32(_crc(data))
    return ds


def checked(ds: h5py.Dataset, path) -> np.ndarray:
    """The data of ``ds``, after its CRC-32 (when it has one) says it is what was written;
    InputError naming the file and the dataset otherwise."""
    data = ds[()]
    crc = ds.attrs.get(CRC)
    if crc is not None and _crc(np.asarray(data)) != int(crc):
        raise InputError(f"{path}: {ds.name} does not match its checksum (damaged file)")
    return data


def fsync_file(path: Path | str) -> None:
    """Flush a closed file's data to the disk (before the rename that publishes it)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def reseal(ds: h5py.Dataset) -> None:
    """Record the checksum of a dataset edited in place (a deliberate change, not damage)."""
    ds.attrs[CRC] = np.uint32(_crc(np.asarray(ds[()])))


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
                     status: Status | str = Status.RUNNING) -> None:
    if kind not in RESULT_KINDS:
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
    a["status"] = Status(status).value
    a["sign_convention"] = "tension_positive"


def _open_error(path: Path, exc: OSError) -> InputError:
    """Say why ``path`` did not open: a live writer, permissions, or a damaged file."""
    live = holder(path)
    if live is not None and live.get("pid") != os.getpid():  # not our own lock (resume)
        return InputError(f"{path}: is being written by {describe(live)}; read it when that "
                          "run has finished")
    if isinstance(exc, PermissionError) or not os.access(path, os.R_OK):
        return InputError(f"{path}: cannot read it (permission denied)")
    first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return InputError(f"{path}: not a readable HDF5 file (truncated or damaged): {first}")


def verify(f: h5py.File, path: Path) -> None:
    """Read every dataset and attribute once, so that damage anywhere in the file (caught by
    the checksums of the format) is reported on opening, not as wrong numbers later or not at
    all (a reader that uses only part of a file would otherwise accept a damaged one)."""
    def visit(name, obj):
        attrs = dict(obj.attrs.items())
        if isinstance(obj, h5py.Dataset):
            data = obj[()]
            if CRC in attrs and _crc(np.asarray(data)) != int(attrs[CRC]):
                raise InputError(f"{path}: {obj.name} does not match its checksum (damaged file)")

    with reading(path, "it"):
        dict(f.attrs.items())
        f.visititems(visit)


def open_result(path: Path | str, kinds: str | tuple[str, ...], mode: str = "r") -> h5py.File:
    """Open a result file and check that it is a femdem file of one of ``kinds``, that no
    dataset declares more data than the file holds, and, for the small kinds, that every byte
    of it reads (:func:`verify`) and every array holds what the physics needs
    (:mod:`femdem_cli.io.validate`)."""
    path = Path(path)
    kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    if not path.exists():
        raise InputError(f"{path}: file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a result file")
    check_input_file(path, "a result file")  # h5py would wait on a FIFO for ever
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise _open_error(path, exc) from None
    try:
        schema, kind = identity(f)
    except (OSError, KeyError, ValueError, TypeError) as exc:
        f.close()
        raise InputError(f"{path}: its root attributes cannot be read (damaged file): "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if schema != SCHEMA:
        f.close()
        raise InputError(f"{path}: not a femdem result file (schema {schema!r}, expected {SCHEMA!r})")
    if kind not in kinds:
        f.close()
        raise InputError(f"{path}: is a {kind!r} file, expected {' or '.join(map(repr, kinds))}")
    try:
        with reading(path, "it"):
            validate.check_declared_sizes(f, path)  # metadata only, before any data is read
        if kind in VERIFIED_KINDS:
            verify(f, path)
            with reading(path, "it"):
                validate.check_file(f, path, kind)  # what the physics needs of the arrays
    except InputError:
        f.close()
        raise
    return f


@contextlib.contextmanager
def reading(path: Path | str, what: str = "it"):
    """Turn whatever a damaged or foreign file raises while it is read into one InputError."""
    try:
        yield
    except InputError:
        raise
    except (OSError, KeyError, ValueError, TypeError, IndexError, AttributeError,
            RuntimeError) as exc:
        if is_full(exc):  # a result written inside the block met a full disk: not the input
            raise
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: cannot read {what} (damaged or inconsistent file): "
                         f"{first}") from None

