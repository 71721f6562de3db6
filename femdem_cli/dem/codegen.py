"""Code-generation settings of the vectorised DEM kernels.

Three things keep LLVM from vectorising a gather loop that numba compiles with its defaults:

* **aliasing**: numba does not tell LLVM that two array arguments never share memory, and a
  store that may alias an indexed load (a gather) defeats the vectoriser — no run-time check can
  bound an indirect access. :class:`NoAliasCompiler` is numba's default pipeline with its
  ``noalias`` flag set (the flag numba itself sets for the bodies of proven alias-free
  ``prange`` loops), so every pointer argument is marked ``noalias``. A kernel compiled with it
  must never be passed two views of the same memory; its docstring says so.
* **division checks**: the default ``error_model="python"`` branches around every division to
  raise ZeroDivisionError; ``error_model="numpy"`` gives IEEE results (inf/NaN, which the engine
  already reports as a status).
* **vector width**: LLVM's tuning for this CPU family prefers 256-bit vectors even where
  AVX-512 exists; :func:`configure_cpu_features` lifts that preference (``-prefer-256-bit``).

``VECTOR_KERNEL`` bundles the options for ``@njit(**VECTOR_KERNEL)``. FMA contraction is allowed
(``contract``) but no reassociation and no no-NaN assumption: sums keep their order and an
instability still shows as NaN.
"""

from __future__ import annotations

import os

from numba.core.compiler import Compiler

FASTMATH = {"contract", "arcp", "nsz"}
# tuning features lifted on top of the host's (only where the host has AVX-512)
_WIDE = ",-prefer-256-bit"


class NoAliasCompiler(Compiler):
    """numba's default nopython pipeline with every pointer argument marked ``noalias``."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags = flags.copy()
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


VECTOR_KERNEL = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": FASTMATH,
                 "pipeline_class": NoAliasCompiler}


def host_features() -> str:
    import llvmlite.binding as ll

    return ll.get_host_cpu_features().flatten()


def configure_cpu_features() -> str | None:
    """Let LLVM use 512-bit vectors on an AVX-512 host; returns the feature string set, or None.

    It sets ``numba.config.CPU_FEATURES`` (what the ``NUMBA_CPU_FEATURES`` variable sets), which
    numba reads when it creates its code generator, i.e. at the first compilation or cache load
    of the process. ``femdem_cli.dem`` calls this on import, before any of its kernels exist, so
    every process that runs a DEM kernel — the CLI, spawned pool workers (they import the task's
    module, hence this package) and dask workers — compiles with the same settings. The numba
    cache keys its entries on (target triple, CPU name, feature string), so these entries never
    mix with entries compiled under other settings. A ``NUMBA_CPU_FEATURES`` set by the user
    wins; ``FEMDEM_VECTOR_WIDTH=256`` keeps LLVM's default preference.
    """
    import numba

    if os.environ.get("NUMBA_CPU_FEATURES") or os.environ.get("FEMDEM_VECTOR_WIDTH") == "256":
        return None
    if numba.config.CPU_FEATURES is not None:
        return None
    try:
        feats = host_features()
    except Exception:  # pragma: no cover - no LLVM host query: keep numba's default
        return None
    if "+avx512f" not in feats:
        return None
    numba.config.CPU_FEATURES = feats + _WIDE
    return numba.config.CPU_FEATURES
