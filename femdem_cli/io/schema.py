"""The names of schema ``femdem/1`` that readers and writers share, and its strings read back.

A result file's root says what it is (``schema``, ``kind``: :func:`identity`); a group whose
name starts with :data:`TMP` is one being written. Kept apart from :mod:`~femdem_cli.io.h5`
(the format, opening) and :mod:`~femdem_cli.io.outputs` (where a result is written) so that
both can use it without either importing the other.
"""

from __future__ import annotations

SCHEMA = "femdem/1"
RESULT_KINDS = ("revs", "selected", "dem_biaxial", "fem_biaxial", "sweep")  # root `kind`
# kinds small enough to read whole on opening (a few MB at paper size; FE files are not)
VERIFIED_KINDS = ("revs", "selected", "dem_biaxial", "sweep")
# prefix of a group being written: renamed to its final name once complete, so a group with a
# final name is whole (a kill mid-write leaves only a TMP group, which a resume removes)
TMP = ".tmp-"


def attr_text(value) -> str | None:
    """A string attribute as ``str`` (None when it is missing): h5py gives fixed-length
    strings as bytes (undecodable bytes, of a damaged or foreign file, are replaced rather
    than raised, so the reader can name what it found)."""
    if value is None:
        return None
    return value.decode(errors="replace") if isinstance(value, bytes) else str(value)


def attributes(attrs) -> dict:
    """An attribute set as a dict, its strings as ``str`` (numbers as they are)."""
    return {k: (v.decode(errors="replace") if isinstance(v, bytes) else v)
            for k, v in attrs.items()}


def identity(f) -> tuple[str | None, str | None]:
    """(schema, kind) of an open result file (None for a missing one)."""
    return attr_text(f.attrs.get("schema")), attr_text(f.attrs.get("kind"))
