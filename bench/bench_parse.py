"""G-code parse throughput: contourlab's validating parser against the PyPI package gcodeparser.

Both parse the same CAM-style file (short G1 moves with an explicit G1 on every line, an arc
every 40 lines, occasional feed changes, N numbers on some lines). contourlab's time covers the
whole job: tokenising, every LinuxCNC validation, arc centres, unit conversion and the numpy
Program; gcodeparser only tokenises into objects. gcodeparser ignores lines without a G, M or T
command, so a modal file (``--modal``: no G1 on continuation lines) flatters it; the default
file is the fair comparison.

Run: ``python bench/bench_parse.py [--lines N] [--repeats K] [--modal] [--plan] [--json FILE]``.
The measurement itself is :func:`contourlab.bench.parse_throughput`, which ``contourlab bench``
runs too; ``generate()`` and ``measure()`` remain for scripts that used them.
"""

from __future__ import annotations

import argparse
import json
import sys

from contourlab.bench import cam_program, parse_throughput


def generate(lines: int = 200000, seed: int = 0, modal: bool = False) -> str:
    """A CAM-style program of about ``lines`` lines (mm, G17), as text."""
    return cam_program(lines, seed=seed, modal=modal)


def measure(lines: int = 200000, repeats: int = 3, modal: bool = False, plan: bool = False) -> dict:
    """:func:`contourlab.bench.parse_throughput` (lines/s of both parsers, medians)."""
    return parse_throughput(lines, repeats, modal=modal, plan=plan)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lines", type=int, default=200000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--modal", action="store_true", help="no G1 on continuation lines")
    ap.add_argument("--plan", action="store_true", help="also time parse + plan")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    r = measure(args.lines, args.repeats, modal=args.modal, plan=args.plan)
    kind = "modal" if args.modal else "explicit G1"
    print(f"{r['lines']} lines ({kind}), {r['blocks']} blocks, median of {r['repeats']}")
    print(f"contourlab parse_gcode  {r['parse_lines_per_s']:12,.0f} lines/s")
    if r["gcodeparser_lines_per_s"] is None:
        print("gcodeparser is not installed (pip install contourlab[bench])")
    else:
        print(f"gcodeparser GcodeParser {r['gcodeparser_lines_per_s']:12,.0f} lines/s")
        print(f"ratio                   {r['ratio']:12.2f}x")
    if "parse_plan_lines_per_s" in r:
        print(f"contourlab parse + plan {r['parse_plan_lines_per_s']:12,.0f} lines/s")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(r, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
