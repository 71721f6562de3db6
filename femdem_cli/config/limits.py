"""Limits a config is held to before any work: the memory a run will need (issue 19, item 5).

:func:`fem_memory_bytes` estimates the peak memory of a fem-biaxial run from its mesh and its
loading; :func:`check` (called by the command layer, ``commands/common.preflight``) refuses a
config whose estimate exceeds ``--max-memory`` (default: :func:`default_max_memory`, 80 % of
the machine's physical memory; ``FEMDEM_MAX_MEMORY`` sets it too) with one line naming the keys
and the bytes. The constants are measured, not derived (docs/cli.md, "Memory").
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from femdem_cli.errors import InputError

# Peak RSS of `fem-biaxial configs/smoke/fe_elastic.yaml` to 0.1 % in 4 steps, less the
# 90 MB of the interpreter and its imports, on 2026-12-18: 256 MB at 40 x 40 (1600
# elements), 1000 MB at 80 x 80 (6400 elements): 156-160 kB per element, linear in the count.
ELEMENT_BYTES = 160_000
# what every load step adds per element to the rows kept in memory and rewritten each step:
# displacement (about 3 nodes of 2 doubles) and 4 Gauss points of stress (4 doubles) and three
# scalars: 48 + 4 * 56 bytes, rounded up
ELEMENT_STEP_BYTES = 300
BASE_BYTES = 100 * 2**20  # the interpreter, numpy, scipy, numba, h5py (90 MB measured)
# A DEM material's REVs, one per Gauss point, where they live (the workers, or the driver with
# the serial and threads executors). Measured 2026-12-18 on the paper's explicit 5 x 10 run
# (200 REVs of 400 disks on 2 process workers): 411 MB per worker, against 210 MB for a worker
# of the smoke run (4 REVs of 40 disks) -- 201 MB for 100 x 400 grains, 5.3 kB a grain
# (kernel arrays, neighbour lists, committed and trial copies); the driver 238 MB.
GRAIN_BYTES = 5_500
WORKER_BYTES = 210 * 2**20  # a worker process with its compiled kernels
DEM_DRIVER_BYTES = 100 * 2**20  # the driver's DEM imports and kernels (smoke driver: 197 MB)
DEFAULT_FRACTION = 0.8    # of physical memory: the rest for the system and other processes
ENV = "FEMDEM_MAX_MEMORY"


def fem_steps(cfg) -> int:
    """The rows the run keeps: implicit, its fewest load steps (every step at
    ``fem.max_step``); explicit, one every ``fem.explicit.row_every`` of axial strain."""
    if cfg.fem.scheme == "explicit":
        return max(1, math.ceil(cfg.loading.max_axial_strain / cfg.fem.explicit.row_every))
    return max(1, math.ceil(cfg.loading.max_axial_strain / cfg.fem.max_step))


def rev_grains(cfg) -> int:
    """Grains of the largest REV the config's pattern names in its REV file (0: no DEM
    material, or a file the run's own reading will refuse with its own message)."""
    if getattr(cfg, "material", None) is None or cfg.material.kind != "dem" or not cfg.revs:
        return 0
    if not Path(cfg.revs).is_file():   # a FIFO or a device would block the open: refused later
        return 0
    import h5py

    try:
        with h5py.File(cfg.revs, "r") as f:
            revs = f["revs"]
            return max((revs[k]["radius"].shape[0] for k in revs
                        if isinstance(revs[k], h5py.Group) and "radius" in revs[k]), default=0)
    except (OSError, KeyError, TypeError, ValueError, IndexError):
        return 0


def fem_memory_bytes(cfg, grains: int | None = None) -> int:
    """Estimated peak memory (bytes) of a fem-biaxial run: its mesh and its fewest steps, and
    with a DEM material one REV of ``grains`` (default: read from the REV file) per Gauss point
    plus the executor's worker processes."""
    ne = cfg.mesh.nx * cfg.mesh.ny
    need = BASE_BYTES + ne * (ELEMENT_BYTES + ELEMENT_STEP_BYTES * (fem_steps(cfg) + 1))
    grains = rev_grains(cfg) if grains is None else grains
    if grains:
        ex = getattr(cfg, "executor", None)
        workers = ex.workers if ex is not None and ex.kind in ("process", "dask") else 0
        need += DEM_DRIVER_BYTES + workers * WORKER_BYTES + 4 * ne * grains * GRAIN_BYTES
    return int(need)


def physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def default_max_memory() -> int | None:
    phys = physical_memory()
    return None if phys is None else int(DEFAULT_FRACTION * phys)


_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def parse_bytes(text: str, source: str = "--max-memory") -> int:
    """``16G``, ``500M``, ``2.5g``, ``1e9`` (bytes; K/M/G/T are powers of 1024)."""
    m = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", str(text))
    if not m:
        raise InputError(f"{source} {text!r}: give bytes, e.g. 16G, 500M or 2e9")
    value = float(m.group(1)) * _UNITS[m.group(2).lower()]
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{source} {text!r}: must be a positive size")
    return int(value)


def max_memory(option: str | None = None) -> tuple[int | None, str]:
    """The limit and where it came from: ``--max-memory``, ``FEMDEM_MAX_MEMORY``, the machine."""
    if option is not None:
        return parse_bytes(option), "--max-memory"
    if os.environ.get(ENV):
        return parse_bytes(os.environ[ENV], ENV), ENV
    return (default_max_memory(),
            f"the default --max-memory ({DEFAULT_FRACTION:.0%} of this machine's memory)")


def _size(b: float) -> str:
    return f"{b / 2**30:.1f} GiB ({b:.3g} bytes)"


def check(cfg, max_memory_option: str | None = None) -> None:
    """Refuse (InputError, exit 2) a config whose estimated memory exceeds the limit."""
    if not (hasattr(cfg, "mesh") and hasattr(cfg, "loading") and hasattr(cfg, "fem")):
        return  # only fem-biaxial's memory grows with its config
    limit, source = max_memory(max_memory_option)
    if limit is None:
        return
    grains = rev_grains(cfg)
    need = fem_memory_bytes(cfg, grains)
    if need > limit:
        m = cfg.mesh
        revs = f" with {4 * m.nx * m.ny} REVs of {grains} grains" if grains else ""
        raise InputError(f"mesh.nx={m.nx}, mesh.ny={m.ny}: {m.nx * m.ny} elements{revs} need "
                         f"about {_size(need)} by the memory estimate, more than {source}, "
                         f"{_size(limit)}; use a coarser mesh or raise --max-memory")
