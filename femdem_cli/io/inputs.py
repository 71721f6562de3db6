"""The input files a run reads: regular files only (:func:`check_input_file`), and their content
hashes, recorded in its result and checked on ``--resume``.

A resume continues a run from what it recorded; if an input (the REVs of ``revs``/``--revs``,
a ``ranking``) was replaced since, the continued result would mix two inputs (a sweep's runs
tested on two REV sets) with nothing to show it. The config's text says which files, not what
they held, so each input's bytes are hashed (SHA-256) when a run starts and stored in the root
attribute :data:`ATTR`; a resume hashes them again and refuses any that differ (exit 2 naming
the file). Content, not path or time: the same bytes copied elsewhere (``--revs`` given anew)
or touched are the same input, and the config's path to it is not compared
(``config/resume.py``); nor is where the work runs.

Inputs are named by their role (``revs``, ``ranking``; a sweep names them by path, which its
config fixes), so a file given anew under another path is compared with what it replaces; no
path is stored, so a result does not depend on where its inputs lay.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Mapping

from femdem_cli.errors import InputError
from femdem_cli.io.schema import attr_text

ATTR = "input_sha256"  # root attribute: JSON {role: hex digest} (no path: see above)
_BLOCK = 1 << 20


def file_type(path: Path) -> str:
    """What a path that is not a regular file is, in words (for a one-line refusal)."""
    mode = os.stat(path).st_mode
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_input_file(path: Path, what: str = "an input file") -> None:
    """Refuse an input that is not a regular file (a FIFO would block the open for ever, a
    device would be read without end). Missing files and folders are the caller's to report."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError:
        return
    if not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: is {file_type(path)}, not {what}; give a regular file")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_BLOCK), b""):
            h.update(block)
    return h.hexdigest()


def digests(inputs: Mapping[str, object]) -> dict[str, tuple[Path, str]]:
    """{role: (path, sha256)} of the inputs given (None skipped). A missing or unreadable file
    is left out: its reader reports it in its own words."""
    out = {}
    for role, p in inputs.items():
        if p is None:
            continue
        path = Path(p)
        check_input_file(path, "a result file")  # hashing a FIFO would wait for ever
        if not path.is_file():
            continue
        try:
            out[role] = (path, sha256(path))
        except OSError:
            continue
    return out


def record(attrs, found: dict[str, tuple[Path, str]]) -> None:
    """Store ``found`` (:func:`digests`) in a result's root attributes."""
    attrs[ATTR] = json.dumps({role: h for role, (_, h) in found.items()}, sort_keys=True)


def stored(attrs) -> dict[str, str] | None:
    """What a result recorded; None for a file written before inputs were recorded."""
    text = attr_text(attrs.get(ATTR))
    if text is None:
        return None
    try:
        data = json.loads(text)
    except ValueError:
        return {}   # damaged: nothing matches, the resume is refused
    return data if isinstance(data, dict) else {}


def check(attrs, found: dict[str, tuple[Path, str]], result: Path) -> None:
    """Refuse to continue ``result`` when an input's content is not what it recorded."""
    old = stored(attrs)
    if old is None:  # written before inputs were recorded: nothing to compare with
        return
    for role, (path, digest) in found.items():
        if old.get(role) != digest:
            raise InputError(f"{path}: changed since the run in {result} started (its "
                             "content hash differs from the one recorded); restore it, or pass "
                             "--overwrite to start again with this one")
