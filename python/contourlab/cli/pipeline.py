"""The steps every simulating command takes: load, plan, simulate with progress, report, write."""

from __future__ import annotations

import argparse

from ..gcode import parse_file
from ..machine import Machine
from ..metrics import Metrics
from ..output import write_json, write_npz
from ..planner import plan
from ..progress import ProgressBar
from ..report import metrics_table
from ..simulate import simulate
from .common import parse_start


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """--npz and --json."""
    g = parser.add_argument_group("outputs")
    g.add_argument("--npz", metavar="FILE", help="save arrays t, reference, position, command, contour_error")
    g.add_argument("--json", metavar="FILE", help="save the metrics as JSON")


def load_and_plan(args):
    """Machine, program and plan from --machine, --start and PROGRAM."""
    machine = Machine.load(args.machine)
    program = parse_file(args.program, start=parse_start(getattr(args, "start", None)))
    return plan(program, machine)


def simulate_with_progress(planned, spec, keep: bool = True):
    """simulate() with a progress bar on stderr for long runs."""
    bar = ProgressBar(f"{spec.label:>14}")
    try:
        return simulate(planned, spec, keep=keep, progress=bar)
    finally:
        bar.close()


def print_summary(planned, runs, stream) -> None:
    """Program, machine and the metrics table."""
    m0: Metrics = runs[0].metrics
    print(f"program  {m0.program}  ({len(planned.program)} blocks, {m0.sim_time_s:.3f} s at Ts = {m0.ts_s * 1e3:g} ms)",
          file=stream)
    print(f"machine  {m0.machine}  (axes {planned.machine.axis_names})", file=stream)
    for w in planned.warnings:
        print(f"warning: {w}", file=stream)
    print(metrics_table([r.metrics for r in runs]), file=stream)


def write_run_outputs(args, planned, runs) -> None:
    """--json (one object for one run, else a list) and --npz (first run's arrays)."""
    if getattr(args, "json", None):
        data = [r.metrics.to_dict() for r in runs]
        write_json(args.json, data[0] if len(data) == 1 else data)
    if getattr(args, "npz", None):
        r = runs[0]
        write_npz(args.npz, t=r.t, reference=r.reference, position=r.position, command=r.command,
                  contour_error=r.contour_error, axes=list(r.axis_names))
