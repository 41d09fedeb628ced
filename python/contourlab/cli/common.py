"""Options and steps shared by the commands that run simulations."""

from __future__ import annotations

import argparse

import numpy as np

from ..controllers import (CONTROLLERS, DEFAULT_HORIZON, DEFAULT_INTEGRAL, DEFAULT_Q, DEFAULT_R, DEFAULT_S,
                           ESTIMATORS, ControllerSpec)
from ..errors import OptionError
from ..machine import Machine


def add_machine_options(parser: argparse.ArgumentParser) -> None:
    """--machine and --start."""
    parser.add_argument("--machine", default="mill-xyz", metavar="NAME|FILE.toml",
                        help="machine preset (%s) or TOML file (default: mill-xyz)" % ", ".join(Machine.preset_names()))
    parser.add_argument("--start", default=None, metavar="X,Y[,Z]",
                        help="where the axes start, at rest, mm (default: 0,0,0)")


def add_tuning_options(parser: argparse.ArgumentParser) -> None:
    """The RHC tuning flags."""
    g = parser.add_argument_group("contouring controller tuning")
    g.add_argument("--estimator", choices=ESTIMATORS, default=None,
                   help="rhc contour-error estimator: reference (the paper's) or foot (default)")
    g.add_argument("--horizon", type=int, default=None, metavar="N",
                   help=f"rhc horizon, control steps (default {DEFAULT_HORIZON})")
    g.add_argument("--q", type=float, default=None, metavar="Q",
                   help=f"rhc stage contour-error weight, 1/mm^2 (default {DEFAULT_Q:g})")
    g.add_argument("--s", type=float, default=None, metavar="S",
                   help=f"rhc terminal contour-error weight, 1/mm^2 (default {DEFAULT_S:g})")
    g.add_argument("--r", type=float, default=None, metavar="R",
                   help=f"rhc control-effort weight, 1/V^2 (default {DEFAULT_R:g}); raise it if a run diverges")
    g.add_argument("--integral", type=float, default=None, metavar="W",
                   help="rhc integral-action weight on the integrated contour error, 1/(mm^2 s^2) "
                   f"(default off; {DEFAULT_INTEGRAL:g} is stable on every preset)")


def parse_start(text: str | None) -> tuple[float, float, float]:
    """X,Y[,Z] in mm from --start."""
    if text is None:
        return (0.0, 0.0, 0.0)
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise OptionError(f"--start {text!r}: expected X,Y[,Z] in mm") from None
    if not 1 <= len(values) <= 3 or not all(np.isfinite(values)):
        raise OptionError(f"--start {text!r}: expected X,Y[,Z] in mm")
    return tuple(values + [0.0] * (3 - len(values)))


def controller_spec(name: str, args) -> ControllerSpec:
    """The spec for one controller name with the tuning flags applied."""
    if name not in CONTROLLERS:
        raise OptionError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    tuning = {k: getattr(args, k, None) for k in ("horizon", "q", "s", "r", "integral")}
    estimator = getattr(args, "estimator", None)
    if name == "rhc":
        return ControllerSpec(name=name, estimator=estimator or "foot", **tuning)
    return ControllerSpec(name=name)
