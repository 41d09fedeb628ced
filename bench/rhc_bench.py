"""The C++ RHC step against the straightforward fixed-size Eigen recursion, in one process.

Configures and builds ``bench/cpp`` (the production core from this source tree, by
add_subdirectory, and ``rhc_bench.cpp`` with the yardstick ``rhc_straightforward.hpp``) with
CMake in Release mode, runs it, and prints its JSON: for each case the median microseconds
per step of both, their ratio, and the largest relative difference of their answers.

Run: ``/work/venv/bin/python bench/rhc_bench.py [--repeats K] [--steps STEPS] [--build DIR]
[--json FILE]``. Needs cmake (and ninja, if present, is used) and the cmeel-eigen package.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build(build_dir: Path) -> Path:
    """Configure and build bench/cpp into build_dir; returns the executable."""
    cmake = shutil.which("cmake")
    if cmake is None:
        raise SystemExit("cmake is not installed (pip install cmake)")
    args = [cmake, "-S", str(HERE / "cpp"), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
            f"-DPython_EXECUTABLE={sys.executable}"]
    if shutil.which("ninja"):
        args += ["-G", "Ninja"]
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    subprocess.run([cmake, "--build", str(build_dir), "-j", str(os.cpu_count() or 2)], check=True,
                   stdout=subprocess.DEVNULL)
    return build_dir / "rhc_bench"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--build", default=str(HERE.parent / "build" / "bench-cpp"), metavar="DIR")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    exe = build(Path(args.build))
    out = subprocess.run([str(exe), "--repeats", str(args.repeats), "--steps", str(args.steps)], check=True,
                         capture_output=True, text=True).stdout
    result = json.loads(out)
    print(f"{'case':<16}{'production us':>15}{'straightforward us':>20}{'ratio':>8}{'max rel diff':>14}")
    for key, c in result["cases"].items():
        print(f"{key:<16}{c['production_us']:>15.3f}{c['straightforward_us']:>20.3f}{c['ratio']:>7.2f}x"
              f"{c['max_rel_diff']:>14.1e}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
