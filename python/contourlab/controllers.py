"""Controller selection: names as the CLI spells them, turned into C++ core controllers.

``p``    independent-axis P control (the paper's baseline, no correction).
``pff``  P plus velocity feedforward, u = v_ref / kv (what industry uses).
``ccc``  Koren's cross-coupled controller: PI on the estimated contour-error vector.
``rhc``  the paper's receding-horizon LQ contouring controller (DESIGN.md section 5), with the
         ``reference`` (the paper's) or ``foot`` (this project's) contour-error estimator.

Default RHC tuning and why it is stable
---------------------------------------
Stability is set by the ratio Q/R (and S/R), hardly by the horizon: the controller acts
on the first-order design model while the plant is the second-order loop of paper eq. 22,
so a high contour-error weight turns the correction into a near-deadbeat inversion of the
wrong model, and the loop rings at half the sample rate and diverges. The defaults were
chosen with :func:`contourlab.tuning.spectral_radius` (the exact closed loop of the
second-order plants, the P loops and the linear RHC gain, worst case over every tangent
direction and the standing machine), checked on every shipped preset:

* ``paper-xy``, ``mill-xyz`` (matched axes) and ``paper-xy-realistic`` stay stable for any
  Q/R up to at least 1e5 1/mm^2 per 1/V^2;
* ``paper-xy-mismatch`` (Y axis 1.5x slower) is the binding case: it turns unstable at
  Q/R = S/R of about 2.5e3, for every horizon from 2 to 40.

So the defaults take Q = S = 1000 1/mm^2 with R = 1 1/V^2: a factor 2.5 of gain margin on
the worst preset (the worst-case spectral radius stays the P loops' own 0.962), and then
whole-run simulations of the paper programs and the helix confirm it (``tests/test_rhc.py``
and ``tests/test_paper.py`` run them). N = 20 steps (20 ms, 10 mm of path at 30 m/min)
previews far enough: longer horizons change the steady contour error by under 5 %.
Integral action (``integral`` > 0) is off by default; :data:`DEFAULT_INTEGRAL` = 1e7
1/(mm^2 s^2) keeps every preset's worst-case spectral radius at 0.962 (the mismatched table
turns unstable between 2e8 and 3e8) and brings the contour error of a 0.3 V step load on the
30 degree line below 10 % of its peak within 27 ms. It needs N >= 2: z(k+1) does not depend
on u(k).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import _core
from .errors import OptionError
from .machine import Machine

CONTROLLERS = ("p", "pff", "ccc", "rhc")
ESTIMATORS = ("reference", "foot")

#: RHC horizon N, control steps.
DEFAULT_HORIZON = 20
#: RHC stage and terminal contour-error weights Q and S, 1/mm^2.
DEFAULT_Q = 1000.0
DEFAULT_S = 1000.0
#: RHC control-effort weight R, 1/V^2.
DEFAULT_R = 1.0
#: A stable integral-action weight W, 1/(mm^2 s^2), for ``--integral`` users who want a start.
DEFAULT_INTEGRAL = 1.0e7
#: Cross-coupled controller gains: Kc (V/mm) and Ki (V/(mm s)).
DEFAULT_CCC_KC = 4.0
DEFAULT_CCC_KI = 100.0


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
        RHC horizon N, control steps (None: :data:`DEFAULT_HORIZON`).
    q, s, r : float or None
        RHC weights: stage contour error Q and terminal S (1/mm^2), control effort R (1/V^2)
        (None: the defaults above).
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


def rhc_settings(spec: ControllerSpec) -> dict:
    """The RHC's keyword arguments for ``_core.RhcController`` with the defaults filled in."""
    estimator = spec.estimator or "foot"
    if estimator not in ESTIMATORS:
        raise OptionError(f"unknown estimator {estimator!r}; choose from {', '.join(ESTIMATORS)}")
    horizon = DEFAULT_HORIZON if spec.horizon is None else int(spec.horizon)
    q = DEFAULT_Q if spec.q is None else float(spec.q)
    s = DEFAULT_S if spec.s is None else float(spec.s)
    r = DEFAULT_R if spec.r is None else float(spec.r)
    integral = 0.0 if spec.integral is None else float(spec.integral)
    if horizon < 1:
        raise OptionError(f"--horizon {horizon}: the horizon must be at least 1 control step")
    for flag, value in (("--q", q), ("--s", s), ("--integral", integral)):
        if not value >= 0 or value == float("inf"):
            raise OptionError(f"{flag} {value}: must be a finite weight >= 0")
    if not r > 0 or r == float("inf"):
        raise OptionError(f"--r {r}: the control-effort weight must be positive and finite")
    return dict(horizon=horizon, q=q, s=s, r=r, estimator=estimator, integral=integral)


def make_controller(spec: ControllerSpec, machine: Machine) -> _core.Controller:
    """The C++ controller for a spec on a machine; OptionError for an unknown name or bad tuning."""
    if spec.name == "p":
        return _core.PController()
    if spec.name == "pff":
        return _core.FeedforwardController()
    if spec.name == "ccc":
        return _core.CrossCoupledController(kc=DEFAULT_CCC_KC, ki=DEFAULT_CCC_KI)
    if spec.name == "rhc":
        return _core.RhcController(**rhc_settings(spec))
    raise OptionError(f"unknown controller {spec.name!r}; choose from {', '.join(CONTROLLERS)}")
