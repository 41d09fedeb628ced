"""Peak memory of parsing a 1,000,000-block program and building its exact path (and planning it).

The program is written to a temporary file by this process (so its generation does not count),
then a fresh Python process parses it with ``parse_file``, builds ``build_path`` and, with
``--plan``, plans it on mill-xyz; that process reports its own peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``), which covers the interpreter, numpy, the
extension module, the file text, the line list, the block buffers, the Program and the path.
The budget is 1.5 GB for the whole process.

Run: ``python bench/bench_parse_memory.py [--blocks N] [--plan] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

BUDGET_MB = 1536.0

_CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import numpy, contourlab.gcode, contourlab.geometry
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
from contourlab.gcode import parse_file
from contourlab.geometry import build_path
t1 = time.perf_counter()
program = parse_file(sys.argv[1])
t2 = time.perf_counter()
path = build_path(program)
t3 = time.perf_counter()
out = {"blocks": len(program), "baseline_mb": base / 1024.0, "parse_s": t2 - t1, "build_path_s": t3 - t2}
out["parse_path_peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
if sys.argv[2] == "plan":
    from contourlab.machine import Machine
    from contourlab.planner import plan
    del path
    t4 = time.perf_counter()
    planned = plan(program, Machine.preset("mill-xyz"))
    out["plan_s"] = time.perf_counter() - t4
    out["cycle_time_s"] = planned.cycle_time_s
    out["parse_plan_peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps(out))
"""


def write_program(path: str, blocks: int, seed: int = 0) -> int:
    """Write the benchmark's CAM-style program (:func:`contourlab.bench.cam_program`: short G1
    moves, 1 arc in 40) of about ``blocks`` motion blocks to ``path``; returns its line count."""
    from contourlab.bench import cam_program

    text = cam_program(lines=blocks + 10, seed=seed)  # + the header and footer lines
    with open(path, "w", encoding="ascii") as fh:
        fh.write(text)
    return text.count("\n")


def measure(blocks: int = 1_000_000, plan: bool = False) -> dict:
    """Peak RSS (MB) of a fresh process parsing ``blocks`` blocks and building the path.

    Returns
    -------
    dict
        ``blocks``, ``lines``, ``file_mb``, ``baseline_mb`` (after imports),
        ``parse_path_peak_mb``, ``parse_s``, ``build_path_s``, and with ``plan``:
        ``parse_plan_peak_mb``, ``plan_s``, ``cycle_time_s``; ``budget_mb``.
    """
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "million.ngc")
        lines = write_program(path, blocks)
        size = os.path.getsize(path)
        proc = subprocess.run([sys.executable, "-c", _CHILD, path, "plan" if plan else "path"],
                              capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"measuring process failed:\n{proc.stderr}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result.update(lines=lines, file_mb=size / 1e6, budget_mb=BUDGET_MB)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--blocks", type=int, default=1_000_000)
    ap.add_argument("--plan", action="store_true", help="also plan the program (mill-xyz)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    r = measure(args.blocks, plan=args.plan)
    print(f"{r['blocks']} blocks, {r['lines']} lines, {r['file_mb']:.1f} MB of G-code")
    print(f"baseline after imports     {r['baseline_mb']:8.1f} MB")
    print(f"peak, parse + build_path   {r['parse_path_peak_mb']:8.1f} MB   "
          f"(parse {r['parse_s']:.2f} s, build_path {r['build_path_s']:.2f} s)")
    worst = r["parse_path_peak_mb"]
    if "parse_plan_peak_mb" in r:
        print(f"peak, parse + plan         {r['parse_plan_peak_mb']:8.1f} MB   (plan {r['plan_s']:.2f} s)")
        worst = max(worst, r["parse_plan_peak_mb"])
    ok = worst < r["budget_mb"]
    print(f"budget {r['budget_mb']:.0f} MB: {'ok' if ok else 'EXCEEDED'}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(r, fh, indent=2)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
