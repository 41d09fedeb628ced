"""The arguments of the public functions, checked where a user passes them.

A wrong argument fails at the call with a message in the API's own terms (the function, the
parameter, what it takes), not as an AttributeError from deep inside. Where it is natural, the
obvious alternative is accepted: a G-code file path where a Program is expected, a preset name or
a TOML path where a Machine is, a controller name where a ControllerSpec is.
"""

from __future__ import annotations

import math
import os

import numpy as np

#: Largest coordinate a program may reach, mm (the G-code front end's limit).
from .gcode.codes import MAX_COORDINATE_MM


def _kind(value) -> str:
    return type(value).__name__


def program_argument(program, function: str):
    """A Program from ``program``: a Program, or the path of a G-code file (read with parse_file)."""
    from .program import Program

    if isinstance(program, Program):
        return program
    if isinstance(program, (str, os.PathLike)):
        text = os.fspath(program)
        if isinstance(text, str) and "\n" in text:
            raise TypeError(f"{function}: program is a str with line breaks; pass G-code text through "
                            "parse_gcode(text) first, or give a file path")
        from .gcode import parse_file

        return parse_file(program)
    raise TypeError(f"{function}: program must be a Program (from parse_gcode or parse_file) or the path of "
                    f"a G-code file, got {_kind(program)}")


def machine_argument(machine, function: str):
    """A Machine from ``machine``: a Machine, a preset name, or the path of a TOML machine file."""
    from .machine import Machine

    if isinstance(machine, Machine):
        return machine
    if isinstance(machine, os.PathLike):
        return Machine.from_toml(machine)
    if isinstance(machine, str):
        return Machine.load(machine)
    raise TypeError(f"{function}: machine must be a Machine, a preset name ({', '.join(Machine.preset_names())}) "
                    f"or the path of a machine TOML file, got {_kind(machine)}")


def check_plan_arguments(program, machine):
    """``plan``'s program and machine, converted; the program's coordinates checked.

    Raises
    ------
    TypeError
        Neither a Program nor a path; neither a Machine nor a name or path.
    PlanningError
        A coordinate beyond the front end's range (a start position from ``parse_gcode(start=...)``
        or a Program built by hand), naming the block's line.
    """
    from .errors import PlanningError

    program = program_argument(program, "plan")
    machine = machine_argument(machine, "plan")
    if len(program):
        _check_durations(program)
        ok = (np.isfinite(program.start).all(axis=1) & (np.abs(program.start) <= MAX_COORDINATE_MM).all(axis=1)
              & np.isfinite(program.end).all(axis=1) & (np.abs(program.end) <= MAX_COORDINATE_MM).all(axis=1))
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            raise PlanningError(f"a position beyond ±{MAX_COORDINATE_MM:g} mm or not finite (block {i})",
                                file=program.filename, line=int(program.line[i]))
    return program, machine


#: Slowest programmed feed planned, mm/s: slower is no machining, and its time overflows.
MIN_FEED_MM_S = 1e-6

#: Longest dwell or inverse-time block planned, s (about 30 years).
MAX_BLOCK_TIME_S = 1e9


def _check_durations(program) -> None:
    """Feeds and times a planned time can hold: PlanningError at the first block beyond them."""
    from .errors import PlanningError
    from .program import ARC_CCW, ARC_CW, LINE

    feed_move = np.isin(program.motion, (LINE, ARC_CW, ARC_CCW))
    with np.errstate(invalid="ignore"):
        slow = feed_move & (program.feed > 0) & (program.feed < MIN_FEED_MM_S)
        long = (program.dwell > MAX_BLOCK_TIME_S) | (program.block_time > MAX_BLOCK_TIME_S)
    for bad, what in ((slow, f"a feed rate below {MIN_FEED_MM_S * 60:g} mm/min"),
                      (long, f"a dwell or inverse-time block longer than {MAX_BLOCK_TIME_S:g} s")):
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise PlanningError(f"{what}: nothing a machine can be planned for", file=program.filename,
                                line=int(program.line[i]))


def check_simulate_arguments(planned, spec):
    """``simulate``'s planned path and controller, converted.

    ``spec`` may be None (P control), a ControllerSpec, or a controller name (``"rhc"``,
    ``"rhc-reference"``: the rhc with that estimator).

    Raises
    ------
    TypeError
        ``planned`` is not a PlannedPath (a Program must be planned first), or ``spec`` is neither.
    ControllerError
        An unknown controller name.
    """
    from .controllers import ControllerSpec
    from .planner import PlannedPath
    from .program import Program

    if not isinstance(planned, PlannedPath):
        hint = "; plan it first: plan(program, machine)" if isinstance(planned, (Program, str, os.PathLike)) else ""
        raise TypeError(f"simulate: planned must be a PlannedPath (from plan), got {_kind(planned)}{hint}")
    if spec is None or isinstance(spec, ControllerSpec):
        return planned, spec
    if isinstance(spec, str):
        name, _, estimator = spec.partition("-")
        return planned, ControllerSpec(name, estimator=estimator) if estimator else ControllerSpec(name)
    raise TypeError(f"simulate: spec must be a ControllerSpec or a controller name, got {_kind(spec)}")


def check_start(start, function: str) -> tuple[float, float, float]:
    """A start position, mm: three finite numbers within the front end's coordinate range.

    Raises
    ------
    ValueError
    """
    try:
        values = tuple(float(v) for v in start)
    except (TypeError, ValueError):
        raise ValueError(f"{function}: start must be three numbers (mm), got {start!r}") from None
    if len(values) != 3:
        raise ValueError(f"{function}: start must be three numbers (mm), got {start!r}")
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE_MM for v in values):
        raise ValueError(f"{function}: start must be finite and within ±{MAX_COORDINATE_MM:g} mm, got {start!r}")
    return values
