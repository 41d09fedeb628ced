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
from .errors import DivergenceError, OptionError
from .metrics import Metrics, contour_statistics
from .program import ARC_CCW, ARC_CW, LINE

#: Longest run simulated, control steps: its per-step contour error and time columns stay
#: in memory (17 bytes a step), so 50 M steps (about 14 h at 1 kHz) cost under 1 GB.
MAX_STEPS = 50_000_000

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


def settle_time(machine) -> float:
    """How long a run goes on after the program's last sample, s.

    The axes lag their commands (by v/(Kp kv) on a ramp), so when the reference stops the
    machine has not finished the path. Eight time constants 1/(Kp kv) of the slowest P loop
    bring that lag down by e^-8 (13 mm becomes 4 um at the paper's gains).
    """
    gains = [a.kp * a.kv for a in machine.axes if a.kp > 0]
    return 8.0 / min(gains) if gains else 0.0


def simulate(
    planned,
    spec: ControllerSpec | None = None,
    *,
    keep: bool = True,
    progress: Callable[[int, int], None] | None = None,
    on_chunk: Callable[[dict], None] | None = None,
    chunk_steps: int = CHUNK_STEPS,
    settle_s: float | None = None,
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
    settle_s : float, optional
        Time the run goes on after the program's last sample, the reference holding the end
        point, so lagging axes finish the path, s (default :func:`settle_time`).

    Returns
    -------
    Run

    Raises
    ------
    DivergenceError
        If the state or the command left the sane bound (|tracking error| > 1000 mm or not
        finite): the controller is unstable on this machine.
    OptionError
        If the run would exceed :data:`MAX_STEPS` control steps.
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
    program_steps = int(planned.n_steps)
    if settle_s is None:
        settle_s = settle_time(machine) if program_steps else 0.0
    total = program_steps + int(round(settle_s / machine.ts))
    if total > MAX_STEPS:
        raise OptionError(
            f"{program.filename or 'the program'} runs for {total * machine.ts:.6g} s of machine time "
            f"({total} control steps); contourlab simulates at most {MAX_STEPS} steps "
            f"({MAX_STEPS * machine.ts / 3600:.3g} h at Ts = {machine.ts * 1e3:g} ms): check the dwell times "
            "and inverse-time feeds"
        )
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

    wall = 0.0  # simulation and sampling only: recorders' time in on_chunk is theirs
    done = 0
    while done < total:
        tick = time.perf_counter()
        n = min(chunk_steps, total - done)
        # n steps plus the controller's look-ahead; past the program's end the samples hold
        # the final position with a zero tangent.
        rows = planned.sample_range(done, done + n + horizon)
        segment = np.asarray(rows.segment, dtype=np.int32)
        status, position, velocity, command, contour = sim.run(rows.reference, rows.tangent, segment, rows.arc, n)
        if status.diverged:
            raise DivergenceError(
                f"run diverged at t = {status.time_s:.4f} s (step {status.step}) under {spec.label}: "
                f"{status.reason}; the controller is unstable on machine {machine.name!r}: "
                "increase --r (more control-effort weight) or lower --q/--s",
                time_s=status.time_s,
                step=status.step,
            )
        sl = slice(done, done + n)
        t_all[sl] = rows.t[:n]
        ce_all[sl] = contour
        seg = segment[:n]
        feed_move[sl] = is_feed_motion[seg]
        if done + n > program_steps:  # the settling tail is no feed move
            feed_move[max(done, program_steps) : done + n] = False
        ref = rows.reference[:n]
        err = np.sqrt(((ref - position) ** 2).sum(axis=1))
        tracking_max = max(tracking_max, float(err.max()) if n else 0.0)
        command_max = max(command_max, float(np.abs(command).max()) if n else 0.0)
        if keep:
            kept["reference"][sl] = ref
            kept["position"][sl] = position
            kept["velocity"][sl] = velocity
            kept["command"][sl] = command
            kept["feed"][sl] = rows.feed[:n]
            kept["segment"][sl] = seg
        wall += time.perf_counter() - tick
        if on_chunk:
            on_chunk({"step0": done, "t": rows.t[:n], "reference": ref, "position": position, "velocity": velocity,
                      "command": command, "contour_error": contour, "feed": rows.feed[:n], "segment": seg})
        done += n
        if progress:
            progress(done, total)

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
