"""``contourlab view FILE.rrd``: the viewer it starts and the one-line refusals."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from contourlab.cli import main
from contourlab.cli.view import RRD_MAGIC, open_viewer, viewer_binary
from guard import HANG_GUARD_S

FAKE_VIEWER = """#!{python}
import json, sys
with open({log!r}, "a") as fh:
    fh.write(json.dumps(sys.argv[1:]) + "\\n")
sys.exit({code})
"""


def fake_viewer(tmp_path, code=0):
    """An executable standing in for rerun's viewer: it records its arguments."""
    log = tmp_path / "viewer-calls.jsonl"
    exe = tmp_path / "fake-rerun"
    exe.write_text(FAKE_VIEWER.format(python=sys.executable, log=str(log), code=code))
    exe.chmod(0o755)
    return exe, log


def calls(log: Path):
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


@pytest.fixture
def rrd(tmp_path):
    p = tmp_path / "run.rrd"
    p.write_bytes(RRD_MAGIC + b"\0" * 64)
    return p


@pytest.fixture
def display(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":99")


def test_view_opens_the_file_in_rerun_sdks_viewer(tmp_path, rrd, display, monkeypatch):
    exe, log = fake_viewer(tmp_path)
    monkeypatch.setenv("RERUN_CLI_PATH", str(exe))
    assert main(["view", str(rrd)]) == 0
    assert main(["view", "--web", str(rrd)]) == 0
    assert calls(log) == [[str(rrd)], ["--serve-web", str(rrd)]]


def test_the_installed_viewer_binary_is_found(monkeypatch):
    monkeypatch.delenv("RERUN_CLI_PATH", raising=False)
    exe = Path(viewer_binary())
    assert exe.name.startswith("rerun") and os.access(exe, os.X_OK)


def test_a_viewer_that_fails_fails_the_command(tmp_path, rrd, display, monkeypatch, capsys):
    exe, _ = fake_viewer(tmp_path, code=3)
    monkeypatch.setenv("RERUN_CLI_PATH", str(exe))
    assert main(["view", str(rrd)]) == 1


def test_open_viewer_can_leave_the_viewer_running(tmp_path, rrd, display, monkeypatch):
    exe, log = fake_viewer(tmp_path)
    monkeypatch.setenv("RERUN_CLI_PATH", str(exe))
    proc = open_viewer(rrd, wait=False)
    assert proc.wait(timeout=HANG_GUARD_S) == 0
    assert calls(log) == [[str(rrd)]]


@pytest.mark.parametrize("make, message", [
    (lambda d: d / "missing.rrd", "no such file"),
    (lambda d: d, "is a directory"),
    (lambda d: (d / "run.npz").write_bytes(b"PK\3\4") and d / "run.npz", "expected a .rrd file"),
    (lambda d: (d / "empty.rrd").write_bytes(b"") or d / "empty.rrd", "not a Rerun recording"),
    (lambda d: (d / "fake.rrd").write_bytes(b"not a recording") and d / "fake.rrd", "not a Rerun recording"),
])
def test_files_that_are_no_recording_are_refused_in_one_line(tmp_path, display, monkeypatch, capsys, make, message):
    exe, log = fake_viewer(tmp_path)
    monkeypatch.setenv("RERUN_CLI_PATH", str(exe))
    path = make(tmp_path)
    assert main(["view", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("contourlab: error: ")
    assert calls(log) == []


def test_without_a_display_it_says_so_and_suggests_the_web_viewer(tmp_path, rrd, monkeypatch, capsys):
    if not sys.platform.startswith("linux"):
        pytest.skip("displays are an X11 / Wayland matter")
    exe, log = fake_viewer(tmp_path)
    monkeypatch.setenv("RERUN_CLI_PATH", str(exe))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(rrd)]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--web" in err
    assert main(["view", "--web", str(rrd)]) == 0  # a browser needs no display here
    assert calls(log) == [["--serve-web", str(rrd)]]


def test_a_missing_viewer_binary_is_one_line(tmp_path, rrd, display, monkeypatch, capsys):
    monkeypatch.setenv("RERUN_CLI_PATH", str(tmp_path / "no-such-rerun"))
    assert main(["view", str(rrd)]) == 2
    assert "viewer binary is missing" in capsys.readouterr().err


def test_the_command_line_prints_no_traceback(tmp_path):
    res = subprocess.run([sys.executable, "-m", "contourlab", "view", str(tmp_path / "nope.rrd")],
                         capture_output=True, text=True, timeout=HANG_GUARD_S, env=dict(os.environ, DISPLAY=":99"))
    assert res.returncode == 2
    assert res.stderr.strip() == f"contourlab: error: {tmp_path / 'nope.rrd'}: no such file"
