"""contourlab: a multi-axis contouring-control laboratory.

G-code text -> :class:`Program` -> planned path -> samples -> simulation -> run -> metrics,
recording and plots. The fixed-rate loop (plants, controllers, exact path geometry) is the
C++ core in :mod:`contourlab._core`; everything that happens once per program is Python.
"""

from ._core import CoreError, MAX_AXES, __version__
from .program import Program

__all__ = [
    "CoreError",
    "MAX_AXES",
    "Program",
    "__version__",
]
