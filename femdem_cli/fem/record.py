"""What both schemes hand the runner: one row of the result file, and the protocol they share.

A *row* is a state the file keeps (``/steps``, ``/fields``; row 0 the initial state): a
converged Newton step of the implicit scheme (``biaxial.py``), an output row every
``fem.explicit.row_every`` of axial strain of the explicit one (``explicit.py``). Both count
rows with one counter, ``row`` (rows after row 0), and the runner (experiments/fem_biaxial.py)
drives either through :class:`Scheme` in one loop.

Row scalars (the keys of ``io/fem_file.STEP_KEYS``; the file's names are kept so that every
result written so far reads the same):

* ``dem_steps`` — particle-steps (grains × DEM time steps) spent since the previous row;
* ``iterations`` — Newton iterations of the step (implicit); macro steps of the row (explicit,
  the same number as ``macro_steps``);
* ``EF`` — the out-of-balance ratio: of the converged iterate (implicit), of the residual
  averaged over the row's macro steps (explicit).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.mesh import RectangleMesh


@dataclass(frozen=True)
class RowRecord:
    """One row: its index, its scalars and its fields."""
    row: int
    scalars: dict               # axial_strain, q_over_p, volumetric_strain, top_force, iterations,
                                # step_size, ED, EF, wall_time, dem_steps, step_cuts,
                                # material_time, fe_time, dem_not_equilibrium (+ the explicit
                                # scheme's kinetic_ratio, macro_steps)
    displacement: np.ndarray    # (nn, 2)
    gp_stress: np.ndarray       # (ng, 2, 2)
    gp_dev_strain: np.ndarray   # (ng,)
    gp_cn: np.ndarray           # (ng,)
    gp_localisation: np.ndarray # (ng,)
    history: list               # Newton (E_D, E_F, ‖R_f‖) per iterate; [] for explicit rows
    extra: dict = field(default_factory=dict)   # optional fields (io/fem_file.OPTIONAL_FIELD_KEYS):
                                                # the second gradient's, when it is on

    def fields(self) -> dict:
        """The row's fields by their dataset names (``io/fem_file.FIELD_KEYS`` and, when
        present, ``OPTIONAL_FIELD_KEYS``)."""
        out = {"displacement": self.displacement, "gp_stress": self.gp_stress,
               "gp_dev_strain": self.gp_dev_strain, "gp_cn": self.gp_cn,
               "gp_localisation": self.gp_localisation}
        out.update(self.extra)
        return out


class Scheme(Protocol):
    """A biaxial test the runner can start, continue, run and checkpoint.

    ``checkpoint_each_row``: take the checkpoint of every row in memory (the implicit scheme:
    its rows are expensive, so a stop keeps each) or only when the file is written (the
    explicit one: its rows are cheap, a checkpoint is not)."""
    mesh: RectangleMesh
    law: GaussPointLaw
    gp_labels: np.ndarray
    checkpoint_each_row: bool

    @property
    def row(self) -> int: ...

    @property
    def top_displacement(self) -> float: ...

    def initial_record(self) -> RowRecord: ...

    def checkpoint(self) -> dict: ...

    def restore(self, checkpoint: dict) -> None: ...

    def run(self, target: float, on_row: Callable[[RowRecord], None] | None = None,
            on_note: Callable[[str], None] | None = None) -> tuple[str, str]: ...
