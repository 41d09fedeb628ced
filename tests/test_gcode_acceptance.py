"""bench/nc_files_acceptance.py, the measure of issue 12's acceptance, on a folder made here: it
classifies lathe, configuration-bound, library and complete mill programs as its docstring
says, checks the mill ones with the real command line (on a machine with the extra axes they
move) and prints the figure."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "bench" / "nc_files_acceptance.py"


def load():
    spec = importlib.util.spec_from_file_location("nc_files_acceptance", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its worker function is sent to the pool by name
    spec.loader.exec_module(module)
    return module


def test_classification_and_figure(tmp_path, capsys):
    folder = tmp_path / "nc"
    (folder / "lathe").mkdir(parents=True)
    programs = {
        "square.ngc": "G21 G90\nG0 X0 Y0\nG1 X10 F100\nY10\nX0\nY0\nM2\n",
        "rotary.ngc": "G21 G90\nG1 X10 A90 F100\nG0 B45\nM2\n",
        "comp.ngc": "G21 G90 F100\nG41 D1\nG1 X10\nM2\n",
        "threads.ngc": "G7\nG33 Z-5 K1\nM2\n",
        "lathe/face.ngc": "G0 X1 Z0\nM2\n",
        "probe.ngc": "G38.2 Z-5 F10\nM2\n",
        "hal.ngc": "F#<_hal[motion.feed]>\nG1 X1\nM2\n",
        "lib.ngc": "o<lib> sub\nG1 X#1 F100\no<lib> endsub\nM2\n",
        "calls.ngc": "o<lib> call [5]\nM2\n",
    }
    for name, text in programs.items():
        (folder / name).write_text(text)
    out = tmp_path / "acceptance.json"
    assert load().main([str(folder), "--json", str(out), "--all"]) == 0
    text = capsys.readouterr().out
    result = json.loads(out.read_text())
    kinds = {r["name"].split("/", 1)[1]: r["class"] for r in result["programs"]}
    assert kinds == {"square.ngc": "mill", "rotary.ngc": "mill", "comp.ngc": "mill", "threads.ngc": "lathe",
                     "lathe/face.ngc": "lathe", "probe.ngc": "config", "hal.ngc": "config", "lib.ngc": "library",
                     "calls.ngc": "mill"}
    rotary = next(r for r in result["programs"] if r["name"].endswith("rotary.ngc"))
    assert rotary["axes"] == "AB" and rotary["accepted"]
    assert "accepted 3 of 4 complete mill programs (75.0 %)" in text
    assert "comp.ngc:2:" in text and "cutter radius compensation (G41) is not supported" in text
