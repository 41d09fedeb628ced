"""How many complete mill programs of a folder ``contourlab check`` accepts (issue 12).

Usage::

    python bench/nc_files_acceptance.py FOLDER [FOLDER ...] [--json FILE] [--all]

Every ``*.ngc`` file below the folders is classified, then checked with the real command line
(``contourlab check PROGRAM``, in worker processes, 60 s each). Only *complete mill programs*
count towards the figure; the others are listed with the reason they are not one:

- ``lathe``: a lathe program (G7/G8 diameter mode, G33 threading, G76, G70-G72, G96 constant
  surface speed, or a file under a ``lathe`` folder); rigid tapping (G33.1) and feed per
  revolution (G95) are mill operations: such programs count, and are refused;
- ``config``: needs a particular LinuxCNC configuration: HAL pins or INI values
  (``#<_hal[...]>``, ``#<_ini[...]>``), probing (G38.x needs a probe input), remapped codes,
  PlasmaC's components, a tool changer's M6 remap, or LinuxCNC's own sample tool table;
- ``library``: subroutines without a main program (every motion is inside ``o<...> sub``);
- ``broken``: written to fail (its comments say so, or it is a LinuxCNC error test).

The program's own directory is its subroutine path (LinuxCNC's SUBROUTINE_PATH of the sample
configurations points at ``nc_files``, the folder given here). A program that moves A, B, C, U,
V or W is checked on a machine file with X, Y, Z and those axes (mill-xyz's, its X axis's for the
extra ones), as LinuxCNC would run it on a machine that has them; at most six axes, as the core.

The figure is printed last: ``accepted N of M complete mill programs (P %)``, then each refused
program with its first error line. ``--all`` also lists the accepted ones and the programs that
are not complete mill programs, with their class and reason.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import multiprocessing
import os
import re
import signal
import sys
import tempfile
from pathlib import Path

_TIMEOUT_S = 60

# Hand classification of programs the rules below cannot see through, by file name
# (folder/name relative to the given folder, or a bare name): (class, reason).
KNOWN = {
    "bad-no-feed-rate.ngc": ("broken", "LinuxCNC test program that must be rejected (no feed rate)"),
    "bad-no-ijr.ngc": ("broken", "LinuxCNC test program that must be rejected (arc without I, J, K or R)"),
    "testm6fail.ngc": ("config", "needs iocontrol v2 with a faulted tool changer (its comments say so)"),
    "m6remap.ngc": ("config", "needs the remap configuration (M6 remapped to a subroutine)"),
    "m6demo.ngc": ("config", "demonstrates M6 remapped to an O-word subroutine (needs the remap INI)"),
    "m61demo.ngc": ("config", "demonstrates M61 remapped to an O-word subroutine (needs the remap INI)"),
    "m250.ngc": ("config", "the body of M250, a code of the remap sample configuration"),
    "m75.ngc": ("config", "the body of M75, a code of the remap sample configuration"),
    "m76.ngc": ("config", "the body of M76, a code of the remap sample configuration"),
    "x-trim.ngc": ("config", "for the plasma-5i20 configuration: its touchoff.ngc probes (G38.2)"),
    "nestedcall.ngc": ("broken", "LinuxCNC refuses it too: 'callsub' is no O-word command"),
    "bad_spirals_1.ngc": ("broken", "LinuxCNC refuses it too: an arc whose end radius differs from its "
                          "start radius by 55 % (the radius rule)"),
    "spiral_aggressive.ngc": ("broken", "LinuxCNC refuses it too: an arc whose end radius differs from its "
                              "start radius by 90 % (the radius rule)"),
}

_LATHE = re.compile(r"(?<![A-Z0-9.#<_])G\s*0*(7|8|33|76|70|71|72|96)(?![0-9.])", re.I)
_PROBE = re.compile(r"(?<![A-Z0-9.#<_])G\s*0*38\.[2-5]", re.I)
_CONFIG = re.compile(r"#<\s*_(hal|ini)\s*\[", re.I)
_SUB = re.compile(r"^\s*(?:n\s*[0-9.]+\s*)?o\s*(<[^>]*>|[0-9]+)\s*sub\b", re.I)
_ENDSUB = re.compile(r"^\s*(?:n\s*[0-9.]+\s*)?o\s*(<[^>]*>|[0-9]+)\s*endsub\b", re.I)
_COMMENT = re.compile(r"\([^)]*\)|;.*$")
_MOTION_WORD = re.compile(r"[XYZABCUVW]\s*[-+.\[#0-9]", re.I)



def _code_lines(text: str):
    for line in text.splitlines():
        code = _COMMENT.sub("", line).strip()
        if code and code != "%":
            yield code


def classify(path: Path, root: Path) -> tuple[str, str]:
    """(class, reason) of one program: ``mill`` or one of the classes in the module docstring."""
    rel = path.relative_to(root).as_posix()
    for key in (rel, path.name):
        if key in KNOWN:
            return KNOWN[key]
    text = path.read_text(encoding="utf-8", errors="replace")
    code = list(_code_lines(text))
    joined = "\n".join(code)
    if "/lathe" in "/" + rel.lower() or "lathe" in path.name.lower():
        return "lathe", "a lathe program (lathe folder or name)"
    m = _LATHE.search(joined)
    if m:
        return "lathe", f"lathe code {m.group(0).upper().replace(' ', '')}"
    if _CONFIG.search(joined):
        return "config", "reads HAL pins or INI values (#<_hal[...]>, #<_ini[...]>)"
    if "plasmac" in rel.lower():
        return "config", "PlasmaC program: needs PlasmaC's HAL components and material file"
    if _PROBE.search(joined):
        return "config", "probing (G38.x) needs a probe input"
    # A library: no motion outside the sub ... endsub bodies.
    depth, outside = 0, False
    has_sub = False
    for line in code:
        if _SUB.match(line):
            depth += 1
            has_sub = True
            continue
        if _ENDSUB.match(line):
            depth = max(0, depth - 1)
            continue
        if depth == 0 and (_MOTION_WORD.search(line) or re.search(r"\bo\s*(<[^>]*>|[0-9]+)\s*call\b", line, re.I)):
            outside = True
    if has_sub and not outside:
        return "library", "subroutines only: no motion or call outside o<...> sub"
    if not code:
        return "broken", "empty program"
    return "mill", ""


def _extra_axes(path: Path) -> str:
    """The extra axes (of ABCUVW) the program moves, read by the front end itself ("" when it
    moves none, or cannot be read: check then reports why)."""
    from contourlab.gcode import parse_file

    try:
        program = parse_file(str(path), subroutine_path=[str(path.parent)])
    except Exception:  # noqa: BLE001 - check reports it
        return ""
    return "".join(a for a in program.axes_used if a in "ABCUVW")


def _machine_file(axes: str, folder: str) -> str:
    """A machine TOML with mill-xyz's X, Y, Z and the extra axes named (mill-xyz's X axis)."""
    from contourlab.machine import Machine

    base = Machine.preset("mill-xyz")
    x = base.axes[0]
    axes = axes[: 6 - 3]
    name = Path(folder) / f"mill-xyz{axes.lower()}.toml"
    if name.exists():
        return str(name)
    lines = ["[machine]", f'name = "mill-xyz{axes.lower()}"']
    for field in ("ts", "substep", "rapid_rate", "max_feed", "junction_deviation"):
        if hasattr(base, field):
            lines.append(f"{field} = {getattr(base, field)!r}")
    for letter in "XYZ" + axes:
        lines.append(f"[axes.{letter}]")
        src = base.axes["XYZ".index(letter)] if letter in "XYZ" else x
        for field in ("kp", "plant_order", "kv", "wn", "zeta", "tau", "design_tau", "design_kv",
                      "max_velocity", "max_acceleration", "max_jerk"):
            value = getattr(src, field)
            lines.append(f"{field} = {value!r}" if value != float("inf") else f"{field} = inf")
    name.write_text("\n".join(lines) + "\n")
    return str(name)


def _alarm(signum, frame):
    raise TimeoutError


def check_one(job):
    """Run ``contourlab check`` on one program in this worker: (path, accepted, first error line)."""
    path, machine = job
    from contourlab.cli import main

    signal.signal(signal.SIGALRM, _alarm)
    out, err = io.StringIO(), io.StringIO()
    argv = ["check", path, "--subroutine-path", str(Path(path).parent)]
    if machine:
        argv += ["--machine", machine]
    signal.alarm(_TIMEOUT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except TimeoutError:
        return path, False, f"timed out after {_TIMEOUT_S} s"
    except SystemExit as exc:  # argparse
        code = exc.code
    except BaseException as exc:  # a traceback is a bug: report it as such
        return path, False, f"traceback: {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    if code == 0:
        return path, True, ""
    return path, False, lines[0] if lines else f"exit {code}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", help="folders searched for *.ngc")
    parser.add_argument("--json", help="write every program's class, reason and result here")
    parser.add_argument("--all", action="store_true", help="also list accepted and non-mill programs")
    args = parser.parse_args(argv)

    rows = []
    machines = tempfile.mkdtemp(prefix="contourlab-acceptance-")
    for folder in args.folders:
        root = Path(folder)
        for path in sorted(root.rglob("*.ngc")):
            kind, reason = classify(path, root)
            axes = _extra_axes(path) if kind == "mill" else ""
            rows.append({"program": str(path), "name": f"{root.name}/{path.relative_to(root).as_posix()}",
                         "class": kind, "reason": reason, "axes": axes})
    jobs = [(r["program"], _machine_file(r["axes"], machines) if r["axes"] else None)
            for r in rows if r["class"] == "mill"]
    with multiprocessing.get_context("fork").Pool(min(2, os.cpu_count() or 1), maxtasksperchild=50) as pool:
        results = {p: (ok, msg) for p, ok, msg in pool.imap_unordered(check_one, jobs)}
    for r in rows:
        if r["program"] in results:
            r["accepted"], r["error"] = results[r["program"]]

    mill = [r for r in rows if r["class"] == "mill"]
    accepted = [r for r in mill if r["accepted"]]
    if args.all:
        for kind in ("lathe", "config", "library", "broken"):
            for r in rows:
                if r["class"] == kind:
                    print(f"{kind:8s} {r['program']}: {r['reason']}")
        for r in accepted:
            print(f"accepted {r['program']}" + (f" (axes XYZ{r['axes']})" if r["axes"] else ""))
    for r in mill:
        if not r["accepted"]:
            print(f"refused  {r['program']}: {r['error']}")
    counts = {k: sum(r["class"] == k for r in rows) for k in ("mill", "lathe", "config", "library", "broken")}
    print(f"programs {len(rows)}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    share = 100.0 * len(accepted) / len(mill) if mill else 0.0
    print(f"accepted {len(accepted)} of {len(mill)} complete mill programs ({share:.1f} %)")
    if args.json:
        summary = {"accepted": len(accepted), "complete_mill_programs": len(mill), "counts": counts,
                   "programs": [{k: v for k, v in r.items() if k != "program"} for r in rows]}
        Path(args.json).write_text(json.dumps(summary, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
