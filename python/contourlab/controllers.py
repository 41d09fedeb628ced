"""Controller selection: names as the CLI spells them, turned into C++ core controllers.

``p``   independent-axis P control (the paper's baseline, no correction).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import _core
from .errors import OptionError
from .machine import Machine

CONTROLLERS = ("p",)
ESTIMATORS = ("reference", "foot")


@dataclass(frozen=True)
class ControllerSpec:
    """Which controller to run and its tuning.

    Attributes
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    estimator : str or None
        Contour-error estimator of ``rhc`` (``reference`` or ``foot``); None for others.
    horizon : int or None
        RHC horizon N, control steps (None: the default).
    q, s, r : float or None
        RHC weights: stage contour error Q and terminal S (1/mm^2), control effort R (1/V^2).
    integral : float or None
        Weight of the integrated contour error (1/(mm^2 s^2)); enables integral action.
    """

    name: str = "p"
    estimator: str | None = None
    horizon: int | None = None
    q: float | None = None
    s: float | None = None
    r: float | None = None
    integral: float | None = None

    @property
    def label(self) -> str:
        """Name used in tables and recordings (``rhc-foot`` style when an estimator applies)."""
        return f"{self.name}-{self.estimator}" if self.estimator else self.name


def make_controller(spec: ControllerSpec, machine: Machine) -> _core.Controller:
    """The C++ controller for a spec on a machine; OptionError for an unknown name."""
    if spec.name == "p":
        return _core.PController()
    raise OptionError(f"unknown controller {spec.name!r}; choose from {', '.join(CONTROLLERS)}")
