"""Content hashes of the input files a run reads, recorded in its result and checked on
``--resume``.

A resume continues a run from what it recorded; if an input (the REVs of ``revs``/``--revs``,
a ``ranking``) was replaced since, the continued result would mix two inputs (a sweep's runs
tested on two REV sets) with nothing to show it. The config's text says which files, not what
they held, so each input's bytes are hashed (SHA-256) when a run starts and stored in the root
attribute :data:`ATTR`; a resume hashes them again and refuses any that differ (exit 2 naming
the file). Content, not path or time: the same bytes copied elsewhere (``--revs`` given anew)
or touched are the same input. Where the work runs never enters (``config.base.resume_key``).

Inputs are named by their role (``revs``, ``ranking``; a sweep names them by path, which its
config fixes), so a file given anew under another path is compared with what it replaces; no
path is stored, so a result does not depend on where its inputs lay.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Mapping

from femdem_cli.errors import InputError

ATTR = "input_sha256"  # root attribute: JSON {role: hex digest} (no path: see above)
_BLOCK = 1 << 20


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_BLOCK), b""):
            h.update(block)
    return h.hexdigest()


def digests(inputs: Mapping[str, object]) -> dict[str, tuple[Path, str]]:
    """{role: (path, sha256)} of the inputs given (None skipped). A missing or unreadable file
    is left out: its reader reports it in its own words."""
    from femdem_cli.io.outputs import check_input_file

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
    text = attrs.get(ATTR)
    if text is None:
        return None
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    try:
        data = json.loads(str(text))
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
