"""Benchmark: plan and sample a generated 1,000,000-block program of short G1 moves.

Run ``/work/venv/bin/python bench/bench_planner.py [--blocks N] [--profile trapezoid|scurve|both]
[--shape spiral|staircase] [--json FILE]``. Each case runs in a fresh subprocess so that its
peak RSS is its own.

``spiral`` is what CAM output looks like: a smooth spiral (radius 5 to 50 mm) cut into 0.05 mm
straight moves at F3000 (50 mm/s). ``staircase`` is the planner's worst case: 0.1 mm moves
with a 90° corner at every junction, so every junction binds (and every S-curve run is one
block). Machine: the default ``mill-xyz``. Reported: program build, planning and full sampling
wall times, samples per second, simulated seconds per wall second of the sampler alone, and
the process's peak resident memory (program, exact path and plan together).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np


def spiral_program(n_blocks: int, step_mm: float = 0.05, feed_mm_s: float = 50.0):
    """A spiral polyline of n_blocks straight G1 moves of about step_mm each."""
    from contourlab.program import LINE, Program

    # Archimedean spiral r = r0 + b θ, slowly growing, so ds ≈ r dθ and r dr = b ds:
    # r(s)² = r0² + 2 b s. b is chosen so the spiral ends at r1 after n_blocks steps.
    r0, r1 = 5.0, 50.0
    total = n_blocks * step_mm
    b = (r1 * r1 - r0 * r0) / (2.0 * total)
    s = np.arange(n_blocks + 1) * step_mm
    r = np.sqrt(r0 * r0 + 2.0 * b * s)
    theta = (r - r0) / b
    pts = np.column_stack([r * np.cos(theta), r * np.sin(theta), np.zeros_like(r)])
    del r, theta, s
    return Program.from_columns(
        motion=np.full(n_blocks, LINE, dtype=np.int8),
        start=pts[:-1],
        end=pts[1:],
        feed=np.full(n_blocks, feed_mm_s),
        line=np.arange(1, n_blocks + 1, dtype=np.int32),
        filename="spiral.nc",
    )


def staircase_program(n_blocks: int, step_mm: float = 0.1, feed_mm_s: float = 50.0):
    """n_blocks straight G1 moves alternating +X and +Y: a 90° corner at every junction."""
    from contourlab.program import LINE, Program

    k = np.arange(n_blocks + 1)
    pts = np.column_stack([step_mm * np.ceil(k / 2), step_mm * np.floor(k / 2), np.zeros(n_blocks + 1)])
    return Program.from_columns(
        motion=np.full(n_blocks, LINE, dtype=np.int8),
        start=pts[:-1],
        end=pts[1:],
        feed=np.full(n_blocks, feed_mm_s),
        line=np.arange(1, n_blocks + 1, dtype=np.int32),
        filename="staircase.nc",
    )


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def measure(n_blocks: int, profile: str, shape: str) -> dict:
    from contourlab.machine import Machine
    from contourlab.planner import plan

    t0 = time.perf_counter()
    program = spiral_program(n_blocks) if shape == "spiral" else staircase_program(n_blocks)
    t1 = time.perf_counter()
    machine = Machine.preset("mill-xyz").replace(profile=profile)
    planned = plan(program, machine)
    t2 = time.perf_counter()
    samples = 0
    checksum = 0.0
    for chunk in planned.samples(65536):
        samples += len(chunk)
        checksum += float(chunk.reference[-1, 0])
    t3 = time.perf_counter()
    return {
        "blocks": n_blocks,
        "shape": shape,
        "profile": profile,
        "runs": planned.n_runs,
        "build_program_s": round(t1 - t0, 3),
        "plan_s": round(t2 - t1, 3),
        "sample_s": round(t3 - t2, 3),
        "samples": samples,
        "cycle_time_s": round(planned.cycle_time_s, 3),
        "samples_per_s": round(samples / (t3 - t2)),
        "sampler_realtime_factor": round(planned.cycle_time_s / (t3 - t2), 1),
        "plan_blocks_per_s": round(n_blocks / (t2 - t1)),
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "checksum": checksum,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=1_000_000)
    ap.add_argument("--profile", choices=["trapezoid", "scurve", "both"], default="both")
    ap.add_argument("--shape", choices=["spiral", "staircase", "all"], default="all")
    ap.add_argument("--json", help="write the results to this file")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.blocks, args.profile, args.shape)))
        return 0
    profiles = ["trapezoid", "scurve"] if args.profile == "both" else [args.profile]
    shapes = ["spiral", "staircase"] if args.shape == "all" else [args.shape]
    results = []
    for shape, profile in [(sh, pr) for sh in shapes for pr in profiles]:
        out = subprocess.run(
            [sys.executable, __file__, "--child", "--blocks", str(args.blocks), "--profile", profile,
             "--shape", shape],
            check=True, capture_output=True, text=True,
        )
        res = json.loads(out.stdout.strip().splitlines()[-1])
        results.append(res)
        print(
            f"{shape:9s} {profile:9s} blocks={res['blocks']} runs={res['runs']} plan={res['plan_s']:.2f}s "
            f"({res['plan_blocks_per_s']:,} blocks/s) sample={res['sample_s']:.2f}s "
            f"({res['samples']:,} samples, {res['samples_per_s']:,}/s, {res['sampler_realtime_factor']}x real time) "
            f"cycle={res['cycle_time_s']:.1f}s peak_rss={res['peak_rss_mb']:.0f} MB"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"load_average_1min": os.getloadavg()[0], "cpus": os.cpu_count(), "results": results}, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
