"""The steps every simulating command takes: load, plan, simulate with progress, report, write.

Outputs and interruption
------------------------
``--rrd`` is streamed while the runs simulate (one recording for the whole command), so a run
that is interrupted (Ctrl-C) or diverges leaves a readable ``.rrd`` with what was simulated.
``--json``, ``--npz`` and ``--plot`` are written only after every run succeeded, each
atomically (temp file and rename): they are complete or absent, never half-written.

Two ways to use this module:

* explicitly: ``runs = simulate_runs(args, planned, specs)`` (``compare``; the recommended
  form for every command), then :func:`print_summary` and :func:`write_run_outputs`;
* step by step, as ``run`` does: :func:`load_and_plan` remembers the command's options for
  the plan it returns, :func:`simulate_with_progress` then streams into the command's
  ``--rrd`` by itself, and :func:`write_run_outputs` closes it before writing the rest.
"""

from __future__ import annotations

import argparse
import atexit
import os
import weakref
from pathlib import Path

from ..errors import OptionError
from ..machine import Machine
from ..metrics import Metrics
from ..output import write_json, write_npz
from ..progress import ProgressBar
from ..report import metrics_table
from .common import parse_start

_OUTPUT_OPTIONS = ("rrd", "json", "npz", "plot")


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """--rrd, --json, --npz and --plot."""
    g = parser.add_argument_group("outputs")
    g.add_argument("--rrd", metavar="FILE", help="write a Rerun recording (streamed while simulating; "
                   "open it with `rerun FILE`)")
    g.add_argument("--json", metavar="FILE", help="save the metrics as JSON")
    g.add_argument("--npz", metavar="FILE", help="save arrays t, reference, position, command, contour_error")
    g.add_argument("--plot", metavar="FILE.png", help="save a PNG: programmed and actual paths (error "
                   "magnified, factor stated) and contour error over time")


def check_output_paths(args) -> None:
    """Fail before simulating if an output file cannot be created (missing directory).

    Raises
    ------
    OptionError
    """
    for opt in _OUTPUT_OPTIONS:
        value = getattr(args, opt, None)
        if not value:
            continue
        p = Path(value)
        parent = p.parent if str(p.parent) else Path(".")
        if p.is_dir():
            raise OptionError(f"--{opt} {value}: is a directory")
        if not parent.is_dir():
            raise OptionError(f"--{opt} {value}: directory {str(parent)!r} does not exist")
        if not os.access(parent, os.W_OK):
            raise OptionError(f"--{opt} {value}: directory {str(parent)!r} is not writable")


class _CommandOutputs:
    """What one command writes, tied to the plan it simulates: options and the open recording."""

    def __init__(self, args, planned):
        self.args = args
        self._planned = weakref.ref(planned)
        self.recording = None

    @property
    def planned(self):
        return self._planned()

    def open_recording(self, specs):
        """The command's recording (opened on first use, declaring ``specs``), or None."""
        rrd = getattr(self.args, "rrd", None)
        if not rrd:
            return None
        if self.recording is None:
            from ..recording import Recording

            try:
                self.recording = Recording(rrd, self.planned, list(specs))
            except RuntimeError as exc:  # rerun's file sink: cannot create the file
                raise OptionError(f"--rrd {rrd}: {exc}") from None
        else:
            for spec in specs:
                try:
                    self.recording.name_of(spec)
                except KeyError:
                    self.recording.add_controller(spec)
        return self.recording

    def close_recording(self) -> None:
        rec, self.recording = self.recording, None
        if rec is not None:
            rec.close()


# Plans made by load_and_plan -> their command's outputs. Keyed by id() (PlannedPath is an
# unhashable dataclass); each entry holds a weak reference and is dropped with its plan.
_COMMANDS: dict[int, _CommandOutputs] = {}


@atexit.register
def _close_open_recordings() -> None:
    # A command that returned without write_run_outputs (an unexpected error after its runs)
    # must still leave a complete file: rerun's own exit flush does not wait for the writer.
    for command in list(_COMMANDS.values()):
        _close_quietly(command)


def _outputs_for(planned) -> _CommandOutputs | None:
    out = _COMMANDS.get(id(planned))
    if out is not None and out.planned is not planned:  # id reused by another object
        del _COMMANDS[id(planned)]
        return None
    return out


def _register(args, planned) -> _CommandOutputs:
    out = _CommandOutputs(args, planned)
    key = id(planned)
    _COMMANDS[key] = out
    weakref.finalize(planned, _COMMANDS.pop, key, None)
    return out


def load_and_plan(args):
    """Machine, program and plan from --machine, --start and PROGRAM.

    Also checks that the output files can be created (before a long simulation, not after)
    and remembers the command's output options for the plan returned.
    """
    from ..gcode import parse_file  # imported here: the front end is only needed by commands that read programs
    from ..planner import plan

    check_output_paths(args)
    machine = Machine.load(args.machine)
    from .program_options import program_kwargs

    program = parse_file(args.program, start=parse_start(getattr(args, "start", None)), **program_kwargs(args))
    planned = plan(program, machine)
    _register(args, planned)
    return planned


def simulate_with_progress(planned, spec, keep: bool = True, *, recording=None, force: bool = False):
    """simulate() with a progress bar on stderr for long runs, streaming into a recording.

    Parameters
    ----------
    planned : PlannedPath
    spec : ControllerSpec
    keep : bool
        Keep the per-step arrays (needed for --npz, --plot).
    recording : contourlab.recording.Recording, optional
        Stream the run into it. By default, the ``--rrd`` of the command whose
        :func:`load_and_plan` made ``planned`` (if any).
    force : bool
        Simulate an unstable rhc tuning anyway (``--force``).

    Returns
    -------
    Run

    Notes
    -----
    If the run fails (divergence, Ctrl-C), the command's own recording is closed here, so the
    file is complete with every step simulated; the exception propagates.
    """
    from ..simulation import simulate

    command = None
    if recording is None:
        command = _outputs_for(planned)
        if command is not None:
            recording = command.open_recording([spec])
    on_chunk = recording.chunk_logger(spec) if recording is not None else None
    bar = ProgressBar(f"{spec.label:>14}")
    try:
        run = simulate(planned, spec, keep=keep, progress=bar, on_chunk=on_chunk, force=force)
        if recording is not None:
            recording.log_metrics(spec, run.metrics)
        return run
    except BaseException:
        if command is not None:
            _close_quietly(command)
        raise
    finally:
        bar.close()


def _close_quietly(command: _CommandOutputs) -> None:
    # Closing after a failure must not replace the failure (e.g. KeyboardInterrupt) with its own.
    try:
        command.close_recording()
    except Exception:  # noqa: BLE001
        pass


def simulate_runs(args, planned, specs, keep: bool = True) -> list:
    """Simulate several controllers on one plan into one recording (``--rrd``).

    Parameters
    ----------
    args : argparse.Namespace
        The command's options (``rrd`` is used here; the rest by :func:`write_run_outputs`).
    planned : PlannedPath
    specs : sequence of ControllerSpec
        The runs, in order; all are declared to the recording up front so that entity names
        (``rhc-foot`` / ``rhc-reference`` when both estimators run) and the blueprint are final.
    keep : bool
        Keep per-step arrays.

    Returns
    -------
    list of Run
        The recording is complete (closed) when this returns or raises.
    """
    command = _outputs_for(planned) or _register(args, planned)
    specs = list(specs)
    runs = []
    try:
        recording = command.open_recording(specs)
        for spec in specs:
            runs.append(simulate_with_progress(planned, spec, keep=keep, recording=recording,
                                               force=bool(getattr(args, "force", False))))
    except BaseException:
        _close_quietly(command)
        raise
    command.close_recording()
    return runs


def print_summary(planned, runs, stream) -> None:
    """Program, machine and the metrics table."""
    m0: Metrics = runs[0].metrics
    print(f"program  {m0.program}  ({len(planned.program)} blocks, {m0.sim_time_s:.3f} s at Ts = {m0.ts_s * 1e3:g} ms)",
          file=stream)
    print(f"machine  {m0.machine}  (axes {planned.machine.axis_names})", file=stream)
    for w in planned.warnings:
        print(f"warning: {w}", file=stream)
    print(metrics_table([r.metrics for r in runs]), file=stream)


def write_run_outputs(args, planned, runs, *, json_list: bool | None = None) -> None:
    """Close the command's recording, then write --json, --npz and --plot (each atomically).

    Parameters
    ----------
    args : argparse.Namespace
    planned : PlannedPath
    runs : list of Run
        All succeeded (call this only after every run finished).
    json_list : bool, optional
        --json as a list of metric objects even for one run (``compare``); by default one
        run writes one object and several write a list.

    Notes
    -----
    --npz of one run holds ``t``, ``reference``, ``position``, ``velocity``, ``command``,
    ``contour_error`` and ``axes``; of several runs, ``t``, ``reference``, ``axes``,
    ``controllers`` and per run ``position_<c>``, ``velocity_<c>``, ``command_<c>``,
    ``contour_error_<c>`` (``<c>`` the recording's entity name).
    """
    from ..recording import controller_names

    command = _outputs_for(planned)
    if command is not None:
        command.close_recording()
    if getattr(args, "json", None):
        data = [r.metrics.to_dict() for r in runs]
        single = len(data) == 1 if json_list is None else not json_list
        write_json(args.json, data[0] if single else data)
    if getattr(args, "npz", None):
        if len(runs) == 1:
            r = runs[0]
            write_npz(args.npz, t=r.t, reference=r.reference, position=r.position, velocity=r.velocity,
                      command=r.command, contour_error=r.contour_error, axes=list(r.axis_names))
        else:
            names = controller_names([r.spec for r in runs])
            arrays = {"t": runs[0].t, "reference": runs[0].reference, "axes": list(runs[0].axis_names),
                      "controllers": names}
            for name, r in zip(names, runs):
                arrays[f"position_{name}"] = r.position
                arrays[f"velocity_{name}"] = r.velocity
                arrays[f"command_{name}"] = r.command
                arrays[f"contour_error_{name}"] = r.contour_error
            write_npz(args.npz, **arrays)
    if getattr(args, "plot", None):
        from ..plots import plot_runs

        plot_runs(args.plot, planned, runs)
