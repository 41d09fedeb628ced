"""Identifying an axis's velocity loop from a measured response (``contourlab identify``).

measure (CSV) -> :func:`read_csv` -> :class:`Measurement` -> :func:`identify` ->
:class:`Identification` (kv, wn, zeta or tau, delay, uncertainty, the design model) ->
a machine file (:mod:`.machine_file`) and a figure (:mod:`.plot`)::

    from contourlab.identify import read_csv, identify
    ident = identify(read_csv("y-step.csv"), order=2, delay=True)
    ident.loop.wn, ident.estimates["wn"].sd      # rad/s

Modules: :mod:`.measurement` (CSV reading), :mod:`.response` (the models' exact sampled
response), :mod:`.fit` (output-error least squares), :mod:`.synthesis` (measurements from
the project's plant), :mod:`.example` (the shipped example data), :mod:`.machine_file`,
:mod:`.plot`. The fit needs scipy.
"""

from .fit import Estimate, Identification, IdentificationError, identify
from .measurement import Measurement, MeasurementError, parse_column_map, read_csv
from .response import VelocityLoop, simulate

__all__ = [
    "Estimate",
    "Identification",
    "IdentificationError",
    "Measurement",
    "MeasurementError",
    "VelocityLoop",
    "identify",
    "parse_column_map",
    "read_csv",
    "simulate",
]
