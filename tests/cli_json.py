"""The CLI run in-process, and the JSON a command writes, for tests that check what it reports."""

from __future__ import annotations

import json

from contourlab.cli import main


def cli(capsys, *argv):
    """Run the CLI in-process: (exit code, stdout, stderr); a traceback fails the test."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def check_json(tmp_path, text, *options, name="p.ngc"):
    """``contourlab check --json`` of a program text (written to ``tmp_path/name``): the JSON
    as a dict; the command must succeed."""
    prog = tmp_path / name
    prog.write_text(text)
    out = tmp_path / (name + ".json")
    assert main(["check", str(prog), "--json", str(out), *map(str, options)]) == 0
    return json.loads(out.read_text())
