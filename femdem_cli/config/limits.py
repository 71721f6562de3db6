"""Limits a config is held to before any work: the memory a run will need (issue 19, item 5)
and the macro steps of an explicit run (issue 29).

:func:`fem_memory_bytes` estimates the peak memory of a fem-biaxial run from its mesh and its
loading; :func:`check` (called by the command layer, ``commands/common.preflight``) refuses a
config whose estimate exceeds ``--max-memory`` (default: :func:`default_max_memory`, 80 % of
the machine's physical memory; ``FEMDEM_MAX_MEMORY`` sets it too) with one line naming the key
that drives it and the bytes, and an explicit run estimated to take more than
``MAX_MACRO_STEPS`` (:func:`macro_steps`). The constants are measured, not derived
(docs/cli.md, "Memory" and "Run length").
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


def fem_steps(cfg) -> float:
    """The rows the run keeps: implicit, its fewest load steps (every step at
    ``fem.max_step``, a top displacement); explicit, one every ``fem.explicit.row_every`` of
    axial strain. A float: a config may ask more than any count (inf for a spacing of 1e-320)."""
    if cfg.fem.scheme == "explicit":
        n = cfg.loading.max_axial_strain / cfg.fem.explicit.row_every
    else:
        n = cfg.loading.max_axial_strain * cfg.mesh.height / cfg.fem.max_step
    return max(1.0, float(math.ceil(n)) if math.isfinite(n) else math.inf)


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


def fem_memory_terms(cfg, grains: int | None = None) -> dict[str, float]:
    """Estimated peak memory (bytes) of a fem-biaxial run by what drives it: ``mesh`` (the
    interpreter and the elements), ``rows`` (each row kept, per element), ``revs`` (with a DEM
    material: one REV of ``grains``, default read from the REV file, per Gauss point, and the
    executor's worker processes)."""
    ne = cfg.mesh.nx * cfg.mesh.ny
    terms = {"mesh": float(BASE_BYTES + ne * ELEMENT_BYTES),
             "rows": ne * ELEMENT_STEP_BYTES * (fem_steps(cfg) + 1), "revs": 0.0}
    grains = rev_grains(cfg) if grains is None else grains
    if grains:
        ex = getattr(cfg, "executor", None)
        workers = ex.workers if ex is not None and ex.kind in ("process", "dask") else 0
        terms["revs"] = float(DEM_DRIVER_BYTES + workers * WORKER_BYTES
                              + 4 * ne * grains * GRAIN_BYTES)
    return terms


def fem_memory_bytes(cfg, grains: int | None = None) -> float:
    """Estimated peak memory (bytes) of a fem-biaxial run: its mesh and its fewest steps, and
    with a DEM material one REV of ``grains`` (default: read from the REV file) per Gauss point
    plus the executor's worker processes (:func:`fem_memory_terms`)."""
    return sum(fem_memory_terms(cfg, grains).values())


def physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def default_max_memory() -> int | None:
    phys = physical_memory()
    return None if phys is None else int(DEFAULT_FRACTION * phys)


_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


# No machine has this much memory (8 EiB, the most a 64-bit size counts): a larger limit is a
# slip of the keyboard (1e400 reads as infinity), not a limit.
MAX_BYTES = 2**63


def parse_bytes(text: str, source: str = "--max-memory") -> int:
    """``16G``, ``500M``, ``2.5g``, ``1e9`` (bytes; K/M/G/T are powers of 1024)."""
    m = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)(?:i?[bB])?\s*", str(text))
    if not m:
        raise InputError(f"{source} {text!r}: give bytes, e.g. 16G, 500M or 2e9")
    try:
        value = float(m.group(1)) * _UNITS[m.group(2).lower()]
    except ValueError:  # "1.2.3"
        raise InputError(f"{source} {text!r}: give bytes, e.g. 16G, 500M or 2e9") from None
    if value > MAX_BYTES:
        raise InputError(f"{source} {text!r}: too large (more than {size(MAX_BYTES)}, more "
                         "than any machine has); give e.g. 16G")
    if not value >= 1:
        raise InputError(f"{source} {text!r}: must be a positive size (at least 1 byte)")
    return int(value)


def max_memory(option: str | None = None) -> tuple[int | None, str]:
    """The limit and where it came from: ``--max-memory``, ``FEMDEM_MAX_MEMORY``, the machine."""
    if option is not None:
        return parse_bytes(option), "--max-memory"
    if os.environ.get(ENV):
        return parse_bytes(os.environ[ENV], ENV), ENV
    return (default_max_memory(),
            f"the default --max-memory ({DEFAULT_FRACTION:.0%} of this machine's memory)")


_SIZE_UNITS = ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")


def size(b: float) -> str:
    """A size for a person: ``64.0 GiB (6.87e+10 bytes)``, in the unit that fits, however
    absurd the number (``1.2e+300 bytes, more than any machine has``)."""
    if not math.isfinite(b):
        return "an unbounded amount (more than any machine has)"
    if b >= 1024 * 2**60:
        return f"{b:.3g} bytes (more than any machine has)"
    k = min(max(int(math.log(max(b, 1.0), 1024)), 0), len(_SIZE_UNITS) - 1)
    if k == 0:
        return f"{b:.0f} bytes"
    return f"{b / 1024 ** k:.1f} {_SIZE_UNITS[k]} ({b:.3g} bytes)"


def _count(n: float) -> str:
    return f"{n:.3g}" if math.isfinite(n) else "unboundedly many"


def _about(n: float) -> str:
    return f"about {n:.3g}" if math.isfinite(n) else "unboundedly many"


def check(cfg, max_memory_option: str | None = None, revs: str | Path | None = None) -> None:
    """Refuse (InputError, exit 2) a config whose estimated memory exceeds the limit, or
    whose explicit run would take absurdly many macro steps (:func:`check_macro_steps`).
    ``revs``: the REV file a dem-biaxial run reads (its ``--revs``; default ``cfg.revs``)."""
    if hasattr(cfg, "n_particles"):
        return _refuse_above(generate_memory_terms(cfg), max_memory_option, _generate_words(cfg))
    if hasattr(cfg, "sample_every"):
        path = revs if revs is not None else cfg.revs
        grains = file_grains(path, cfg.labels) if path else 0
        return _refuse_above(dem_biaxial_memory_terms(cfg, grains), max_memory_option,
                             _dem_biaxial_words(cfg, grains, path))
    if not (hasattr(cfg, "mesh") and hasattr(cfg, "loading") and hasattr(cfg, "fem")):
        return  # show-config, demo, bench: sizes of their own
    limit, source = max_memory(max_memory_option)
    if limit is not None:
        grains = rev_grains(cfg)
        terms = fem_memory_terms(cfg, grains)
        need = sum(terms.values())
        if need > limit:
            raise InputError(f"{_memory_driver(cfg, terms, grains)} need "
                             f"{'about ' if math.isfinite(need) else ''}{size(need)} by "
                             f"the memory estimate, more than {source}, {size(limit)}; "
                             f"{_memory_advice(cfg, terms)} or raise --max-memory")
    check_macro_steps(cfg)


# ------------------------------------------------------------------- the DEM commands
# Peak RSS of generate-revs (1 REV, a short preparation) on 2026-12-24: 217 MB at 200 grains,
# 251 MB at 20 000: 1.8 kB a grain being prepared (positions, velocities, forces, the cell
# lists and contacts), rounded up
GEN_GRAIN_BYTES = 2_000
SAMPLE_BYTES = 8 * 32   # one row of a dem-biaxial test's samples (6 + N_CRIT doubles, rounded)


def _at_once(cfg, items: int) -> tuple[int, int]:
    """(items worked on at once, worker processes) of a DEM command's executor."""
    ex = cfg.executor
    if ex.kind == "serial" or items <= 1:
        return 1, 0
    k = min(ex.workers, items)
    return k, (k if ex.kind in ("process", "dask") else 0)


def generate_memory_terms(cfg) -> dict[str, float]:
    """Estimated peak memory (bytes) of generate-revs: the interpreter and its DEM kernels,
    the worker processes, and one REV of ``n_particles`` per item worked on at once."""
    k, procs = _at_once(cfg, cfg.count)
    return {"base": float(BASE_BYTES + DEM_DRIVER_BYTES + procs * WORKER_BYTES),
            "revs": float(k) * cfg.n_particles * GEN_GRAIN_BYTES}


def _generate_words(cfg):
    def driver(terms):
        k, procs = _at_once(cfg, cfg.count)
        if max(terms, key=terms.get) == "base":
            return _base_words(cfg, procs)
        return (f"n_particles={cfg.n_particles}: {k} REV(s) of {cfg.n_particles} grains at a "
                f"time (executor {cfg.executor.kind}, {cfg.executor.workers} workers)",
                "lower n_particles (or executor.workers)")
    return driver


def _base_words(cfg, procs: int) -> tuple[str, str]:
    return (f"executor.kind={cfg.executor.kind}, executor.workers={cfg.executor.workers}: "
            f"the interpreter, its DEM kernels and {procs} worker process(es)",
            "use fewer executor.workers")


def file_grains(path, labels=None) -> int:
    """Grains of the largest REV in a REV file (of ``labels``, when given; 0: a file the
    run's own reading refuses, with its own message)."""
    if not path or not Path(path).is_file():
        return 0
    import h5py

    try:
        with h5py.File(path, "r") as f:
            revs = f["revs"]
            names = [k for k in revs if labels is None or k in labels] or list(revs)
            return max((revs[k]["radius"].shape[0] for k in names
                        if isinstance(revs[k], h5py.Group) and "radius" in revs[k]), default=0)
    except (OSError, KeyError, TypeError, ValueError, IndexError):
        return 0


def dem_biaxial_memory_terms(cfg, grains: int) -> dict[str, float]:
    """Estimated peak memory (bytes) of dem-biaxial: the interpreter, the worker processes,
    and per test run at once one REV of ``grains`` and its samples (one row every
    ``sample_every`` of axial strain)."""
    tests = len(cfg.labels) if cfg.labels else 6
    k, procs = _at_once(cfg, tests)
    rows = cfg.max_axial_strain / cfg.sample_every + 2
    return {"base": float(BASE_BYTES + DEM_DRIVER_BYTES + procs * WORKER_BYTES),
            "revs": float(k) * grains * GRAIN_BYTES,
            "rows": float(k) * rows * SAMPLE_BYTES if math.isfinite(rows) else math.inf}


def _dem_biaxial_words(cfg, grains: int, path):
    def driver(terms):
        tests = len(cfg.labels) if cfg.labels else 6
        k, procs = _at_once(cfg, tests)
        if max(terms, key=terms.get) == "base":
            return _base_words(cfg, procs)
        if max(terms, key=terms.get) == "rows":
            rows = _count(cfg.max_axial_strain / cfg.sample_every + 2)
            return (f"sample_every={cfg.sample_every:g}: {rows} samples per test, {k} at a time",
                    "raise sample_every")
        return (f"{path}: REVs of {grains} grains, {k} test(s) at a time",
                "use smaller REVs (or fewer executor.workers)")
    return driver


def select_memory_bytes(revs) -> float:
    """Estimated peak memory (bytes) of select: the interpreter and the new file, built in
    memory (six REVs, the largest of the population, and its summary, as declared)."""
    import h5py

    def declared(obj) -> int:
        total = [0]

        def add(_, o):
            if isinstance(o, h5py.Dataset):
                total[0] += int(o.size or 0) * o.dtype.itemsize
        if isinstance(obj, h5py.Dataset):
            return int(obj.size or 0) * obj.dtype.itemsize
        obj.visititems(add)
        return total[0]

    try:
        with h5py.File(revs, "r") as f:
            groups = f["revs"]
            largest = max((declared(groups[k]) for k in groups), default=0)
            summary = declared(f["summary"]) if "summary" in f else 0
    except (OSError, KeyError, TypeError, ValueError, IndexError):
        return float(BASE_BYTES)  # refused by select's own reading, with its own message
    return float(BASE_BYTES + 2 * (6 * largest + summary))  # the image, then its bytes


def check_select(revs, max_memory_option: str | None = None) -> None:
    """Refuse (exit 2, one line) a select whose REV file declares more than the limit."""
    if not Path(revs).is_file():
        return
    try:
        need = select_memory_bytes(revs)
    except (OSError, RuntimeError, KeyError, ValueError):
        return      # an unreadable file: select's own reader says what is wrong with it
    _refuse_above({"file": need}, max_memory_option,
                  lambda terms: (f"{revs}: its REVs and summary as declared",
                                 "select from a smaller population"))


def _refuse_above(terms: dict, max_memory_option: str | None, words) -> None:
    """InputError (exit 2, one line with the estimate and the key that drives it) when the
    sum of ``terms`` exceeds the limit; ``words(terms)``: (what drives it, what to change)."""
    limit, source = max_memory(max_memory_option)
    need = sum(terms.values())
    if limit is None or need <= limit:
        return
    what, advice = words(terms)
    raise InputError(f"{what} need {'about ' if math.isfinite(need) else ''}{size(need)} by "
                     f"the memory estimate, more than {source}, {size(limit)}; {advice} or "
                     "raise --max-memory")


def _memory_driver(cfg, terms: dict, grains: int) -> str:
    """What the estimate is mostly made of, naming its keys."""
    m = cfg.mesh
    ne = m.nx * m.ny
    if max(terms, key=terms.get) == "rows":
        n = _count(fem_steps(cfg) + 1)
        if cfg.fem.scheme == "explicit":
            return (f"fem.explicit.row_every={cfg.fem.explicit.row_every:g}: {n} output rows "
                    f"of {ne} elements")
        return (f"fem.max_step={cfg.fem.max_step:g}: at least {n} load steps (rows) of {ne} "
                "elements")
    revs = f" with {4 * ne} REVs of {grains} grains" if grains else ""
    return f"mesh.nx={m.nx}, mesh.ny={m.ny}: {ne} elements{revs}"


def _memory_advice(cfg, terms: dict) -> str:
    what = max(terms, key=terms.get)
    if what == "rows":
        key = "fem.explicit.row_every" if cfg.fem.scheme == "explicit" else "fem.max_step"
        return f"raise {key} (fewer rows)"
    if what == "revs":
        return "use a coarser mesh or smaller REVs"
    return "use a coarser mesh"


# ------------------------------------------------------------------------------ macro steps
# The explicit scheme's step count, estimated from the config alone (fem/explicit.py): the
# platen moves at V = transit_strain * c (c the P-wave speed), after a cosine ramp from rest
# over ramp_transits transit times H / c; the time step is dt = safety * 2 / (omega_max
# sqrt(1 + damping)), which is safety * h / (K c sqrt(1 + damping)) for elements of size h:
# the run takes about
#     transits(max_axial_strain) * K * sqrt(1 + damping) * H / (safety * h)
# macro steps (c cancels: no REV file is needed), and at least one per output row. K measured
# on the shipped runs (docs/reproduction.md): 3.8 for linear elastic 2 x 4 meshes and the DEM
# runs before their peak, up to 4.7 once the REVs localise (the bound of a strained REV is
# stiffer): the estimate takes the lowest, so it never exceeds what the run will take.
STEPS_PER_TRANSIT_AND_ELEMENT = 3.8
# Most macro steps a run may be estimated to take. Every macro step calls every Gauss point's
# REV (one DEM step at least): the paper's 5 x 10 run to 8 % takes 38 144 (an hour on 2
# cores; estimated 30 780), the largest shipped configs are estimated at 61 560 (10 x 20 to
# 8 %): 1e6 is 16 x every shipped config's estimate and a day or more of a paper-size run.
MAX_MACRO_STEPS = 1_000_000


def transits(strain: float, transit_strain: float, ramp_transits: float) -> float:
    """P-wave transit times the platen takes to reach ``strain``: the ramp's r transits cover
    transit_strain * r / 2 (the mean of the cosine ramp), then transit_strain per transit."""
    lam, r = transit_strain, ramp_transits
    if strain >= 0.5 * lam * r:
        return strain / lam + 0.5 * r
    # inside the ramp: lam / 2 (tau - r / pi sin(pi tau / r)) = strain, increasing in tau
    lo, hi = 0.0, r
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if 0.5 * lam * (mid - r / math.pi * math.sin(math.pi * mid / r)) < strain:
            lo = mid
        else:
            hi = mid
    return hi


def element_size(mesh) -> float:
    """The size h of the mesh's elements that sets the time step: h for a square, the
    harmonic (1/h^2) mean of the sides of a rectangle (a thin element's short side)."""
    a, b = mesh.width / mesh.nx, mesh.height / mesh.ny
    short, ratio = min(a, b), min(a, b) / max(a, b)   # written to neither overflow nor vanish
    return short * math.sqrt(2.0 / (1.0 + ratio * ratio))


def macro_steps(cfg) -> tuple[float, float, float]:
    """(estimated macro steps, transits, steps per transit) of an explicit run (floats: a
    transit strain of 1e-320 asks inf)."""
    ex = cfg.fem.explicit
    tau = transits(cfg.loading.max_axial_strain, ex.transit_strain, ex.ramp_transits)
    per = (STEPS_PER_TRANSIT_AND_ELEMENT * math.sqrt(1.0 + ex.damping)
           * (cfg.mesh.height / element_size(cfg.mesh)) / ex.safety)
    return max(tau * per, fem_steps(cfg)), tau, per


def check_macro_steps(cfg) -> None:
    """Refuse (exit 2, one line with the estimate) an explicit run estimated to take more than
    MAX_MACRO_STEPS macro steps."""
    if cfg.fem.scheme != "explicit":
        return
    n, tau, per = macro_steps(cfg)
    if n <= MAX_MACRO_STEPS:
        return
    ex = cfg.fem.explicit
    if fem_steps(cfg) >= tau * per:
        raise InputError(f"fem.explicit.row_every={ex.row_every:g}: {_count(n)} output rows, each "
                         f"at least one macro step, beyond the {MAX_MACRO_STEPS:.0e} macro steps "
                         "a run may take; raise fem.explicit.row_every")
    raise InputError(f"{_macro_driver(cfg, tau, per)}: the explicit run needs {_about(n)} macro "
                     f"steps by its estimate ({_about(tau)} P-wave transits of the specimen to "
                     f"loading.max_axial_strain={cfg.loading.max_axial_strain:g}, each "
                     f"{_about(per)} steps of elements {element_size(cfg.mesh):.3g} in size at "
                     f"fem.explicit.safety={ex.safety:g}), beyond the {MAX_MACRO_STEPS:.0e} a "
                     "run may take")


# the most transits and steps per transit of a shipped config (to 8 % at transit strain
# 2e-4, 10 x 20 elements): the factor furthest beyond them names the key to change
SHIPPED_TRANSITS, SHIPPED_STEPS_PER_TRANSIT = 405.0, 152.0


def _macro_driver(cfg, tau: float, per: float) -> str:
    """The key whose value makes the estimate absurd, ``key=value``, and what to do."""
    ex, m = cfg.fem.explicit, cfg.mesh
    if tau / SHIPPED_TRANSITS >= per / SHIPPED_STEPS_PER_TRANSIT:
        if cfg.loading.max_axial_strain / ex.transit_strain >= 0.5 * ex.ramp_transits:
            return (f"fem.explicit.transit_strain={ex.transit_strain:g} (raise it: a faster "
                    "load, or lower loading.max_axial_strain)")
        return f"fem.explicit.ramp_transits={ex.ramp_transits:g} (lower it: a shorter ramp)"
    shipped_elements = SHIPPED_STEPS_PER_TRANSIT * 0.5 / STEPS_PER_TRANSIT_AND_ELEMENT  # H / h
    if 0.5 / ex.safety >= (m.height / element_size(m)) / shipped_elements:
        return f"fem.explicit.safety={ex.safety:g} (raise it: a larger time step)"
    return (f"mesh.width={m.width:g}, mesh.height={m.height:g}, mesh.nx={m.nx}, mesh.ny={m.ny} "
            "(elements far smaller than the specimen: a coarser mesh)")
