"""Benchmark: cost of streaming a run into a Rerun recording against the simulation itself.

A synthetic 10-minute program (600,000 control steps at Ts = 1 ms on ``mill-xyz``: a raster
of lines joined by half-circle arcs, then concentric circles) is simulated under P control
(the cheapest controller, so the hardest ratio for the recorder):

* ``simulate``: ``simulate(planned, spec)`` alone;
* ``simulate + record``: the same with ``Recording.chunk_logger`` as ``on_chunk``, from
  opening the ``.rrd`` to closing it (every entity of the layout, one row per step, the file
  flushed and complete).

The two are interleaved round by round (best of ``--repeat``), so a change of machine load hits
both alike. Prints wall and process-CPU times (CPU includes rerun's encoder/writer threads),
the recording's extra time and the ratios.

    /work/venv/bin/python bench/bench_recording.py [--steps 600000] [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time

import numpy as np

from contourlab.controllers import ControllerSpec
from contourlab.machine import Machine
from contourlab.planner import plan
from contourlab.program import ARC_CCW, ARC_CW, LINE, Program
from contourlab.recording import Recording
from contourlab.simulation import simulate


def synthetic_program(seconds: float, feed: float = 100.0) -> Program:
    """About ``seconds`` of feed moves at ``feed`` mm/s: a zig-zag raster of 60 mm lines joined
    by 2 mm-radius half circles (corners and arcs for the planner), then r = 20 mm circles."""
    rows = []
    x, y = 0.0, 0.0
    length = 0.0
    target = 0.5 * seconds * feed
    direction = 1.0
    while length < target:  # raster: line, half circle, line back, ...
        x1 = x + direction * 60.0
        rows.append((LINE, (x, y, 0), (x1, y, 0), (0, 0, 0)))
        cy = y + 2.0
        rows.append((ARC_CCW if direction > 0 else ARC_CW, (x1, y, 0), (x1, y + 4.0, 0), (x1, cy, 0)))
        x, y = x1, y + 4.0
        direction = -direction
        length += 60.0 + math.pi * 2.0
    while length < 2 * target:  # full circles about (x, y - 20)
        rows.append((ARC_CCW, (x, y, 0), (x, y, 0), (x, y - 20.0, 0)))
        length += 2 * math.pi * 20.0
    motion = np.array([r[0] for r in rows], dtype=np.int8)
    start = np.array([r[1] for r in rows], dtype=float)
    end = np.array([r[2] for r in rows], dtype=float)
    center = np.array([r[3] for r in rows], dtype=float)
    return Program.from_columns(motion=motion, start=start, end=end, center=center,
                                feed=np.full(len(rows), feed), filename="synthetic-raster")


def measure(cases: dict, repeat: int) -> dict:
    """Best wall and process-CPU time of each case, s, the cases interleaved round by round so
    that a change of machine load hits them alike (CPU time includes rerun's own threads)."""
    wall = {k: math.inf for k in cases}
    cpu = {k: math.inf for k in cases}
    out = {}
    for _ in range(repeat):
        for k, f in cases.items():
            c0, t0 = time.process_time(), time.perf_counter()
            out[k] = f()
            wall[k] = min(wall[k], time.perf_counter() - t0)
            cpu[k] = min(cpu[k], time.process_time() - c0)
    return {"wall": wall, "cpu": cpu, "out": out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=600_000, help="about this many control steps")
    ap.add_argument("--repeat", type=int, default=3, help="best of N")
    ap.add_argument("--controller", default="p", help="controller name (default: p, the cheapest)")
    ap.add_argument("--json", help="write the results as JSON")
    args = ap.parse_args(argv)

    machine = Machine.preset("mill-xyz")
    planned = plan(synthetic_program(args.steps * machine.ts), machine)
    spec = ControllerSpec(args.controller, estimator="foot" if args.controller == "rhc" else None)
    print(f"program: {len(planned.program)} blocks, {planned.n_steps} steps ({planned.cycle_time_s:.1f} s), "
          f"machine {machine.name}, controller {spec.label}")

    with tempfile.TemporaryDirectory() as tmp:
        rrd = os.path.join(tmp, "bench.rrd")

        # Warm-up: first imports of rerun and its sink are not what is measured.
        with Recording(rrd, planned, [spec]):
            pass

        def record():
            with Recording(rrd, planned, [spec]) as rec:
                run = simulate(planned, spec, on_chunk=rec.chunk_logger(spec))
                rec.log_metrics(spec, run.metrics)
            return run

        m = measure({"simulate": lambda: simulate(planned, spec), "record": record}, args.repeat)
        size = os.path.getsize(rrd)
    run = m["out"]["record"]
    t_sim, t_rec = m["wall"]["simulate"], m["wall"]["record"]
    c_sim, c_rec = m["cpu"]["simulate"], m["cpu"]["record"]

    steps = run.metrics.steps
    res = {
        "steps": steps,
        "simulate_s": t_sim,
        "record_s": t_rec,
        "record_extra_s": t_rec - t_sim,
        "ratio_record_to_simulate": t_rec / t_sim,
        "ratio_extra_to_simulate": (t_rec - t_sim) / t_sim,
        "simulate_cpu_s": c_sim,
        "record_cpu_s": c_rec,
        "rrd_bytes": size,
        "cpus": os.cpu_count(),
    }
    print(f"simulate              {t_sim:8.3f} s  ({1e6 * t_sim / steps:.2f} us/step)")
    print(f"simulate + record     {t_rec:8.3f} s  (extra {t_rec - t_sim:.3f} s = "
          f"{(t_rec - t_sim) / t_sim:.2f} x simulate)")
    print(f"CPU                   {c_sim:8.3f} s  simulate, {c_rec:.3f} s simulate + record")
    print(f"ratio (simulate + record) / simulate = {t_rec / t_sim:.2f} wall, {c_rec / c_sim:.2f} CPU")
    print(f".rrd size {size / 1e6:.1f} MB ({size / steps:.0f} bytes/step), {os.cpu_count()} CPUs")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
