"""The JSON a CLI command writes, for tests that check what it reports."""

from __future__ import annotations

import json

from contourlab.cli import main


def check_json(tmp_path, text, *options, name="p.ngc"):
    """``contourlab check --json`` of a program text (written to ``tmp_path/name``): the JSON
    as a dict; the command must succeed."""
    prog = tmp_path / name
    prog.write_text(text)
    out = tmp_path / (name + ".json")
    assert main(["check", str(prog), "--json", str(out), *map(str, options)]) == 0
    return json.loads(out.read_text())
