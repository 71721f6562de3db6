"""The scalar parameters every DEM kernel reads: one named tuple of named scalars.

numba compiles a named tuple of scalars to a struct passed by value, so ``prm.dt`` costs what
``prm[DT]`` of the float array it replaces did, and the integrator is an int, not a float
compared after a cast. :func:`dem_scalars` builds it from a state and its
:class:`~femdem_cli.dem.state.DemParams`; the casts keep one numba type for every caller (a
float given as an int would compile the kernels a second time).
"""

from __future__ import annotations

from collections import namedtuple

FIELDS = (
    "kn",           # normal contact stiffness
    "kt",           # tangential contact stiffness
    "mu",           # Coulomb friction coefficient
    "alpha",        # damping ratio of the normal dashpots
    "dt",           # time step
    "skin",         # Verlet skin (a length)
    "reach",        # largest contact distance plus the skin: 2 r_max + skin
    "pressure",     # confining pressure P (the unit of the criteria)
    "dmean",        # mean diameter
    "overlap_max",  # overlap / centre distance counted as a blow-up
    "estar_max",    # E* counted as a kinetic blow-up
    "integrator",   # int: integrators.LEAPFROG or GEAR3
)
DemScalars = namedtuple("DemScalars", FIELDS)


def dem_scalars(*, kn, kt, mu, alpha, dt, skin, reach, pressure, dmean, overlap_max, estar_max,
                integrator) -> DemScalars:
    return DemScalars(float(kn), float(kt), float(mu), float(alpha), float(dt), float(skin),
                      float(reach), float(pressure), float(dmean), float(overlap_max),
                      float(estar_max), int(integrator))
