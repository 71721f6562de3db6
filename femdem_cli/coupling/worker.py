"""The loop of an executor's worker process. Kept apart from ``executors`` (and free of numba
imports) so that a spawned worker sets its thread limits before numba is imported: numba fixes
its thread-pool size from the environment at import and refuses a different value when it
next compiles (a cold cache compiles in the worker)."""

from __future__ import annotations

import os
import traceback


def serve(conn) -> None:
    """Build a shard from the first message, then run the operations sent until told to stop."""
    for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    from femdem_cli.parallel.process_pool import worker_init

    worker_init()
    shard = None
    while True:
        try:
            op, args = conn.recv()
        except EOFError:
            return
        if op == "stop":
            conn.send(("ok", None))
            return
        try:
            if op == "init":
                cls, rest = args[0], args[1:]
                shard = cls(*rest)
                out = None
            else:
                out = getattr(shard, op)(*args)
            conn.send(("ok", out))
        except Exception:  # the driver raises it as an internal error, with the worker's trace
            conn.send(("error", traceback.format_exc()))
