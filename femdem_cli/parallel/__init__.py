"""Running tasks on several cores, one layer a module.

* :mod:`~femdem_cli.parallel.pmap` — the stateless map: a pure function over a list of items,
  serial, on threads, on a spawned process pool or on dask; results in order, each handed to
  the caller as it finishes.
* :mod:`~femdem_cli.parallel.process_pool` — the local pools and their worker processes: how
  every worker starts (one numba thread, dies with its parent, leaves Ctrl-C to the parent) and
  how a pool is stopped at once.
* :mod:`~femdem_cli.parallel.dask_client` — a dask client and the cluster it owns: checked
  before any work, started (local, SLURM) or connected to, its workers waited for, closed.

Work whose state stays in its workers between calls (the REVs of an FE×DEM run) is not here:
``coupling/executors`` builds it on the public functions of these modules, as it is the one
that knows REVs.
"""
