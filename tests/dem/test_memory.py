"""A sheared run with many neighbour rebuilds and a REV call free every array they allocate.

The step itself runs without numba's reference counting (``engine.step`` and
``contact_forces`` are compiled with ``_nrt=False``; numba refuses an allocation or an
array-returning call there), between kernels that do allocate (the rebuild's bins, the REV
call's scratch). Counted by numba's allocation statistics, which need NUMBA_NRT_STATS before
numba starts: a child process."""

from __future__ import annotations

import os
import subprocess
import sys

CHILD = """
import numpy as np
from numba.core.runtime import rtsys
from femdem_cli.dem import protocols
from femdem_cli.dem.prepare import Preparation, prepare
from femdem_cli.dem.rev import PointParams, rev_point
from femdem_cli.dem.state import DemParams, Packed

mat = DemParams()
st, _, _ = prepare(np.random.default_rng(3), Preparation(n_particles=60, shake_diameters=5,
                   min_iterations=500), mat, keep_stages=False)
pk = Packed(st.copy(), mat)
protocols.apply_h(pk.st, pk.prm, np.zeros((2, 2)), 10)       # compiled, warm
rev_point(st, np.zeros((2, 2)), mat, PointParams(IN=1e-3, LE=1, min_iterations=50))
before = rtsys.get_allocation_stats()
ref = pk.st.hc_ref.copy()
# a shear of 0.3 uses up the skin many times over: every rebuild allocates and frees its bins
status, _ = protocols.apply_h(pk.st, pk.prm, np.array([[0.0, 0.3], [0.0, 0.0]]), 20000)
rebuilt = not np.array_equal(ref, pk.st.hc_ref)
_, _, stats = rev_point(st, np.array([[2e-3, 0.0], [0.0, -4e-3]]), mat,
                        PointParams(IN=1e-3, LE=1, min_iterations=2000))
after = rtsys.get_allocation_stats()
print(status, int(rebuilt), after.alloc - before.alloc, after.free - before.free,
      after.mi_alloc - before.mi_alloc, after.mi_free - before.mi_free)
"""


def test_the_step_without_reference_counting_frees_what_is_allocated():
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    status, rebuilt, alloc, free, mi_alloc, mi_free = map(int, out.stdout.split())
    assert status == 0 and rebuilt == 1
    assert alloc > 0                       # the rebuilds did allocate: the count is live
    assert alloc == free and mi_alloc == mi_free
