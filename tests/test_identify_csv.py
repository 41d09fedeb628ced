"""``contourlab identify``: reading measurements, and one clear error line for each malformed file."""

from __future__ import annotations

import numpy as np
import pytest

from contourlab.cli import main
from contourlab.errors import OptionError
from contourlab.identify.measurement import MIN_SAMPLES, MeasurementError, parse_column_map, read_csv

N = 40  # rows in the small files below (>= MIN_SAMPLES)


def rows(n=N):
    """Header and n rows of a plain file: 10 kHz, a 1 V step at row 5, position in um steps."""
    out = ["time_s,command_v,position_mm"]
    for i in range(n):
        out.append(f"{i * 1e-4:.4f},{1.0 if i >= 5 else 0.0},{max(i - 5, 0) * 0.0075:.4f}")
    return out


def write(tmp_path, lines, name="m.csv", encoding="utf-8"):
    p = tmp_path / name
    p.write_text("\n".join(lines) + ("\n" if lines else ""), encoding=encoding)
    return p


def test_standard_columns(tmp_path):
    m = read_csv(write(tmp_path, rows()))
    assert m.samples == N and m.outputs == ["position"]
    assert m.time_s[1] == pytest.approx(1e-4) and m.command_v[5] == 1.0
    assert m.position_mm[-1] == pytest.approx((N - 6) * 0.0075)
    assert m.sample_period_s == pytest.approx(1e-4)


def test_velocity_column_and_comments_and_blank_lines(tmp_path):
    lines = ["# logged by a test", "", "time_s,command_v,velocity_mm_s,position_mm"]
    lines += [f"{i * 1e-4},{0.5},{37.5},{i * 0.00375}" for i in range(N)] + ["", "# end"]
    m = read_csv(write(tmp_path, lines))
    assert m.outputs == ["position", "velocity"] and m.velocity_mm_s[0] == 37.5


def test_column_map_with_scales_semicolons_and_decimal_commas(tmp_path):
    """A drive scope's export: ms, um, quoted names with blanks, ';' and decimal commas, cp1252."""
    lines = ['"Time [ms]";"Vcmd";"Pos [µm]"']
    lines += [f"{i * 0.1:.1f};{1.0 if i >= 5 else 0.0:.1f};{i * 7.5:.1f}".replace(".", ",") for i in range(N)]
    p = write(tmp_path, lines, encoding="cp1252")
    m = read_csv(p, "time=Time [ms]/1000, command=Vcmd, position=Pos [µm]*0.001")
    assert m.time_s[1] == pytest.approx(1e-4)
    assert m.position_mm[2] == pytest.approx(0.015)
    assert m.command_v[5] == 1.0


def test_headerless_halsampler_file_by_column_numbers(tmp_path):
    """halsampler -t: blank-separated, a sample number first, no header."""
    lines = [f"{i} {1.0 if i >= 5 else 0.0} {i * 0.0075}" for i in range(N)]
    m = read_csv(write(tmp_path, lines, "hal.txt"), "time=1*0.0001,command=2,position=3")
    assert m.time_s[3] == pytest.approx(3e-4) and m.position_mm[2] == pytest.approx(0.015)


def test_uneven_times_are_kept(tmp_path):
    lines = ["time_s,command_v,position_mm"]
    lines += [f"{i * 1e-4 + (2e-5 if i % 3 == 1 else 0):.6f},1,{i * 0.01}" for i in range(N)]
    m = read_csv(write(tmp_path, lines))
    assert np.ptp(np.diff(m.time_s)) == pytest.approx(4e-5)


@pytest.mark.parametrize(
    "text,needle",
    [
        ("cmd=x", "unknown key 'cmd'"),
        ("command", "expected KEY=NAME"),
        ("command=", "expected KEY=NAME"),
        ("command=a,command=b", "mapped twice"),
        ("position=p*0", "nonzero"),
        ("time=0", "start at 1"),
    ],
)
def test_bad_column_map_text(text, needle):
    with pytest.raises(OptionError, match=needle):
        parse_column_map(text)


def _cli_error(capsys, argv):
    code = main(["identify", *argv])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1, captured.err  # one line, never a traceback
    assert "Traceback" not in captured.err
    return lines[0]


def _malformed(tmp_path):
    """(file lines, expected LINE:COL, needle) of each malformed case."""
    r = rows()
    nonnum = list(r)
    nonnum[12] = "0.0011,1.0,abc"  # line 13; the position cell starts at column 12
    short = list(r)
    short[20] = "0.0019,1.0"  # line 21
    repeat = list(r)
    repeat[30] = repeat[29]  # line 31 repeats line 30's time
    backwards = list(r)
    backwards[8] = "0.0001,1.0,0.0"  # line 9 goes back in time
    nan = list(r)
    nan[7] = "0.0006,nan,0.0"  # line 8, command column 8
    return {
        "empty": ([], "1:1", "empty file"),
        "comments only": (["# nothing here", "#"], "2:1", "empty file"),
        "missing command": ([x.rsplit(",", 2)[0] + "," + x.rsplit(",", 1)[1] for x in r], "1:1",
                            "no command_v column"),
        "missing output": ([x.rsplit(",", 1)[0] for x in r], "1:1", "no position_mm or velocity_mm_s column"),
        "non-numeric": (nonnum, "13:12", "'position_mm': 'abc' is not a number"),
        "not finite": (nan, "8:8", "'command_v': 'nan' is not a finite number"),
        "short row": (short, "21:11", "row has 2 cells, no 'position_mm' (column 3)"),
        "repeated time": (repeat, "31:1", "'time_s' does not increase"),
        "time going back": (backwards, "9:1", "'time_s' does not increase"),
        "too few samples": (r[: MIN_SAMPLES], f"{MIN_SAMPLES + 1}:1", f"only {MIN_SAMPLES - 1} samples"),
        "header only": (r[:1], "2:1", "only 0 samples"),
    }


@pytest.mark.parametrize("case", ["empty", "comments only", "missing command", "missing output", "non-numeric",
                                  "not finite", "short row", "repeated time", "time going back", "too few samples",
                                  "header only"])
def test_malformed_file_gives_one_line(tmp_path, capsys, case):
    lines, where, needle = _malformed(tmp_path)[case]
    p = write(tmp_path, lines)
    line = _cli_error(capsys, [str(p)])
    assert line.startswith(f"contourlab: error: {p}:{where}: "), line
    assert needle in line
    with pytest.raises(MeasurementError):
        read_csv(p)


@pytest.mark.parametrize(
    "columns,needle,prefix",
    [
        ("command=volts", "--columns command=volts: no such column; columns: time_s, command_v, position_mm", True),
        ("position=9", "--columns position=9: the file has only 3 columns", True),
        ("velocity=command_v", "velocity and command are both column 2", True),
        ("volts=command_v", "--columns: unknown key 'volts'", False),
        ("command=command_v*abc", "no such column", True),
    ],
)
def test_bad_column_mapping_gives_one_line(tmp_path, capsys, columns, needle, prefix):
    p = write(tmp_path, rows())
    line = _cli_error(capsys, [str(p), "--columns", columns])
    assert needle in line
    if prefix:
        assert line.startswith(f"contourlab: error: {p}:1:1: ")


def test_headerless_file_without_a_map_says_to_use_numbers(tmp_path, capsys):
    p = write(tmp_path, [f"{i} 0 {i}" for i in range(N)], "hal.txt")
    line = _cli_error(capsys, [str(p)])
    assert f"{p}:1:1: no time_s column" in line and "no header line, 3 columns" in line and "time=N" in line


def test_unreadable_file(tmp_path, capsys):
    line = _cli_error(capsys, [str(tmp_path / "absent.csv")])
    assert line == f"contourlab: error: {tmp_path / 'absent.csv'}: cannot read the measurement: No such file or directory"
