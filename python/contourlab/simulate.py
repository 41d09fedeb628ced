"""Simulate a planned program: stream its samples through the C++ fixed-rate loop.

``simulate(planned, spec)`` returns a :class:`Run`: the arrays a user looks at (kept unless
``keep=False``, for huge programs) and the :class:`~contourlab.metrics.Metrics`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import _core
from .controllers import ControllerSpec, make_controller
from .errors import DivergenceError
from .metrics import Metrics, contour_statistics
from .program import ARC_CCW, ARC_CW, LINE

#: Steps simulated per call into the core: big enough to amortise the call, small enough
#: that memory stays bounded and progress moves.
CHUNK_STEPS = 65536


@dataclass
class Run:
    """One simulated run.

    Attributes
    ----------
    spec : ControllerSpec
        The controller and its tuning.
    metrics : Metrics
        The run's figures.
    t : (n,) float64
        Sample times, s.
    reference, position, velocity, command : (n, q) float64 or None
        Axis commands R (mm), true positions (mm), velocities (mm/s) and velocity commands (V);
        None when the run was made with ``keep=False``.
    contour_error : (n,) float64
        Distance from the true position to the exact programmed path, mm.
    feed : (n,) float64 or None
        Planned path speed, mm/s.
    segment : (n,) int32 or None
        Program block of every sample.
    axis_names : str
        Axis letters, the column order of the (n, q) arrays.
    """

    spec: ControllerSpec
    metrics: Metrics
    t: np.ndarray
    contour_error: np.ndarray
    reference: np.ndarray | None = None
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    command: np.ndarray | None = None
    feed: np.ndarray | None = None
    segment: np.ndarray | None = None
    axis_names: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def tracking_error(self) -> np.ndarray | None:
        """R - P per axis, mm (None without kept arrays)."""
        if self.reference is None or self.position is None:
            return None
        return self.reference - self.position


def _windows(samples, horizon: int, chunk: int):
    """Yield (rows, n): n steps to run and their sample rows plus `horizon` look-ahead rows.

    Past the program's end the reference holds its last value with a zero tangent (the
    machine stands).
    """
    pending = None
    exhausted = False
    it = iter(samples)
    while True:
        while not exhausted and (pending is None or len(pending["t"]) < chunk + horizon):
            try:
                s = next(it)
            except StopIteration:
                exhausted = True
                break
            cols = {
                "t": s.t,
                "reference": s.reference,
                "tangent": s.tangent,
                "segment": np.asarray(s.segment, dtype=np.int32),
                "arc": s.arc,
                "feed": s.feed,
            }
            pending = cols if pending is None else {k: np.concatenate([pending[k], v]) for k, v in cols.items()}
        if pending is None or len(pending["t"]) == 0:
            return
        available = len(pending["t"])
        n = min(chunk, available - horizon) if not exhausted else min(chunk, available)
        if n <= 0:  # only possible when exhausted is False; loop again to read more
            continue
        need = n + horizon
        if need > available:
            pad = need - available
            rows = {
                "reference": np.vstack([pending["reference"], np.repeat(pending["reference"][-1:], pad, axis=0)]),
                "tangent": np.vstack([pending["tangent"], np.zeros((pad, pending["tangent"].shape[1]))]),
                "segment": np.concatenate([pending["segment"], np.repeat(pending["segment"][-1:], pad)]),
                "arc": np.concatenate([pending["arc"], np.repeat(pending["arc"][-1:], pad)]),
            }
        else:
            rows = {k: pending[k][:need] for k in ("reference", "tangent", "segment", "arc")}
        rows["t"] = pending["t"][:n]
        rows["feed"] = pending["feed"][:n]
        yield rows, n
        pending = {k: v[n:] for k, v in pending.items()}


def simulate(
    planned,
    spec: ControllerSpec | None = None,
    *,
    keep: bool = True,
    progress: Callable[[int, int], None] | None = None,
    on_chunk: Callable[[dict], None] | None = None,
    chunk_steps: int = CHUNK_STEPS,
) -> Run:
    """Simulate a planned program under a controller.

    Parameters
    ----------
    planned : contourlab.planner.PlannedPath
        The planned program (its machine, exact path and samples).
    spec : ControllerSpec, optional
        Controller and tuning; P control by default.
    keep : bool
        Keep the per-step arrays (reference, position, velocity, command); otherwise only
        the contour error and feed-move mask stay in memory.
    progress : callable(done_steps, total_steps), optional
        Called after every chunk.
    on_chunk : callable(dict), optional
        Called after every chunk with its arrays: ``step0`` (int), ``t`` (n,), ``reference``,
        ``position``, ``velocity``, ``command`` (n, q), ``contour_error``, ``feed`` (n,),
        ``segment`` (n,). Recorders stream from here, so an interrupted run keeps what
        was simulated.
    chunk_steps : int
        Steps per call into the core.

    Returns
    -------
    Run

    Raises
    ------
    DivergenceError
        If the state or the command left the sane bound (|tracking error| > 1000 mm or not
        finite): the controller is unstable on this machine.
    """
    spec = spec or ControllerSpec()
    machine = planned.machine
    program = planned.program
    controller = make_controller(spec, machine)
    start = program.start[0] if len(program) else np.zeros(3)
    sim = _core.Simulation(machine.to_core(), planned.path, controller, np.asarray(start, dtype=float))
    coords = machine.path_coordinates
    initial = np.array([start[c] if c >= 0 else 0.0 for c in coords], dtype=float)
    sim.reset(initial, 0, 0.0)
    horizon = sim.horizon
    total = int(planned.n_steps)
    q = machine.q

    t_all = np.empty(total)
    ce_all = np.empty(total)
    feed_move = np.empty(total, dtype=bool)
    kept = {}
    if keep:
        for name in ("reference", "position", "velocity", "command"):
            kept[name] = np.empty((total, q))
        kept["feed"] = np.empty(total)
        kept["segment"] = np.empty(total, dtype=np.int32)
    tracking_max = 0.0
    command_max = 0.0
    is_feed_motion = np.zeros(max(len(program), 1), dtype=bool)
    if len(program):
        is_feed_motion[: len(program)] = np.isin(program.motion, (LINE, ARC_CW, ARC_CCW))

    wall0 = time.perf_counter()
    done = 0
    for rows, n in _windows(planned.samples(chunk_steps), horizon, chunk_steps):
        status, position, velocity, command, contour = sim.run(
            rows["reference"], rows["tangent"], rows["segment"], rows["arc"], n
        )
        if status.diverged:
            raise DivergenceError(
                f"run diverged at t = {status.time_s:.4f} s (step {status.step}) under {spec.label}: "
                f"{status.reason}; the controller is unstable on machine {machine.name!r}: "
                "increase --r (more control-effort weight) or shorten --horizon",
                time_s=status.time_s,
                step=status.step,
            )
        sl = slice(done, done + n)
        t_all[sl] = rows["t"]
        ce_all[sl] = contour
        seg = rows["segment"][:n]
        feed_move[sl] = is_feed_motion[seg]
        ref = rows["reference"][:n]
        err = np.sqrt(((ref - position) ** 2).sum(axis=1))
        tracking_max = max(tracking_max, float(err.max()) if n else 0.0)
        command_max = max(command_max, float(np.abs(command).max()) if n else 0.0)
        if keep:
            kept["reference"][sl] = ref
            kept["position"][sl] = position
            kept["velocity"][sl] = velocity
            kept["command"][sl] = command
            kept["feed"][sl] = rows["feed"]
            kept["segment"][sl] = seg
        if on_chunk:
            on_chunk({"step0": done, "t": rows["t"], "reference": ref, "position": position, "velocity": velocity,
                      "command": command, "contour_error": contour, "feed": rows["feed"], "segment": seg})
        done += n
        if progress:
            progress(done, total)
    wall = time.perf_counter() - wall0

    ce_max, ce_rms, ce_steady = contour_statistics(ce_all[:done], feed_move[:done])
    metrics = Metrics(
        program=str(program.filename or "<program>"),
        controller=spec.name,
        estimator=spec.estimator,
        machine=machine.name,
        steps=done,
        ts_s=machine.ts,
        sim_time_s=done * machine.ts,
        wall_time_s=wall,
        contour_error_max_mm=ce_max,
        contour_error_rms_mm=ce_rms,
        contour_error_max_steady_mm=ce_steady,
        tracking_error_max_mm=tracking_max,
        command_max_v=command_max,
    )
    return Run(spec=spec, metrics=metrics, t=t_all[:done], contour_error=ce_all[:done],
               axis_names=machine.axis_names, extra={"feed_move": feed_move[:done]}, **kept)
