"""Measurements of stored results: what ``plot``'s tables report and the docs quote.

A module here reads result records (:mod:`femdem_cli.io`) or plain arrays and returns numbers;
drawing them is :mod:`femdem_cli.plots`' part. Nothing here imports matplotlib or ``plots/``,
so a script or a test can measure a run without a figure.

* :mod:`.labels`: the paper's REV label order.
* :mod:`.runs`: a fem_biaxial file read into a :class:`~.runs.FemRun` (result and config).
* :mod:`.response`: peak, residual, the rows nearest given strains, two runs' difference.
* :mod:`.costs`: what a run cost (particle-steps, wall time, iterations, cuts), in all or to a
  strain.
* :mod:`.bands`: the shear band of one row, from arrays (inclination, width, onset, the profile
  across it).
* :mod:`.run_bands`: that band measured on the rows of a fem_biaxial result, with the weak REV.
* :mod:`.second_gradient`: a second-gradient run's D, r and its v, |τ| and |v − ∇u| fields.
* :mod:`.localisation`: the first loss of ellipticity (Rice's indicator).
* :mod:`.rev_strength`: the pure DEM strength of a band's REVs, and the chance of a blind band
  being as weak.
* :mod:`.contact_forces`: the normal contact forces of a stored packing (its force chains).
"""
