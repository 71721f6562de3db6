"""FEM×DEM coupling: the one package that knows both ``dem/`` and ``fem/``.

* ``frames``    – co-rotational REV frames: polar split of a step, rotation of σ and C;
* ``shard``     – the REVs of a set of Gauss points (committed and trial) and what runs on them;
* ``executors`` – where shards live: in-process (serial, threads), worker processes, dask;
* ``rev_law``   – the DEM Gauss-point law of ``fem/material.py``;
* ``state_store`` – REV states packed as flat arrays for the checkpoint.
"""
