"""The CLI's promise, driven at random: whatever the options and the machine file say, the answer
is a result (exit 0) or one line (exit 2 for usage and input, 1 for a run that fails), never a
traceback."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contourlab.cli import main

PROGRAM = "G21 G90 G17\nG0 X0 Y0\nG1 X2 Y1 F600\nG2 X3 Y2 I1 J0\nM2\n"

#: Values no field should take, each written as TOML: zero, negative, huge, tiny, non-finite,
#: and of the wrong type.
JUNK = ["0", "-1", "-0.0", "1e308", "5e-324", "inf", "-inf", "nan", '"x"', '"0.5"', "true", "[]", "{}", "3"]

#: Machine fields with a sane value near the default (so that what is valid also runs quickly).
MACHINE_FIELDS = {"ts": (5e-4, 2e-3), "substep": (1e-4, 2e-4), "rapid_rate": (100.0, 1000.0),
                  "max_feed": (100.0, 1000.0), "junction_deviation": (0.001, 0.1), "end_tolerance": (0.01, 1.0),
                  "seed": (0, 10)}
AXIS_FIELDS = {"kp": (0.2, 2.0), "kv": (50.0, 100.0), "wn": (3000.0, 8000.0), "zeta": (0.3, 0.9),
               "tau": (2e-4, 1e-3), "design_tau": (2e-4, 1e-3), "design_kv": (50.0, 100.0),
               "plant_order": (1, 2), "max_velocity": (100.0, 1000.0), "max_acceleration": (1e3, 1e4),
               "max_jerk": (1e5, 1e6), "encoder_resolution": (0.0, 0.001), "command_limit": (0.0, 20.0),
               "noise_std": (0.0, 1e-4), "coulomb": (0.0, 0.05), "viscous": (0.0, 1e-3), "load_step": (-0.2, 0.2),
               "load_step_time": (0.0, 0.2), "ferror": (1.0, 100.0), "min_ferror": (1.0, 100.0)}


def _sometimes(sane, junk, one_in=4):
    """Mostly ``sane``, one time in ``one_in`` ``junk``: most runs must get past validation."""
    return st.integers(1, one_in).flatmap(lambda k: junk if k == 1 else sane)


def _value(lo_hi):
    lo, hi = lo_hi
    if isinstance(lo, int) and isinstance(hi, int):
        sane = st.integers(lo, hi).map(str)
    else:
        sane = st.floats(lo, hi).map(repr)
    return _sometimes(sane, st.sampled_from(JUNK))


@st.composite
def machine_files(draw):
    lines = ["[machine]"]
    for key in draw(st.lists(st.sampled_from(sorted(MACHINE_FIELDS)), max_size=3, unique=True)):
        lines.append(f"{key} = {draw(_value(MACHINE_FIELDS[key]))}")
    names = draw(st.sampled_from([["X", "Y"], ["X", "Y", "Z"], ["X", "Y", "Z", "A"]]))
    if draw(st.integers(0, 5)) == 0:
        names = names + [draw(st.sampled_from(["XY", "x", "Q", "", "Y ", "X"]))]
    for name in names:
        lines.append(f'[axes."{name}"]')
        for key in draw(st.lists(st.sampled_from(sorted(AXIS_FIELDS)), max_size=2, unique=True)):
            lines.append(f"{key} = {draw(_value(AXIS_FIELDS[key]))}")
    return "\n".join(lines) + "\n"


def number_text(lo, hi):
    junk = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.sampled_from(["1e300", "-1e300", "x", "", "1,2", "0x10", "1e-400", "-1"]))
    return _sometimes(st.floats(lo, hi).map(repr), junk)


WEIGHTS = {"--q": (1.0, 1e4), "--s": (1.0, 1e4), "--r": (1e-3, 10.0), "--lag": (0.0, 1e3), "--integral": (0.0, 1e5)}


@st.composite
def options(draw, tuning=True):
    argv = []
    if draw(st.booleans()):
        n = draw(st.sampled_from([2, 2, 3, 0, 1, 4]))
        argv.append("--start=" + ",".join(draw(number_text(-100.0, 100.0)) for _ in range(n)))
    if not tuning:
        return argv
    for flag, lo_hi in WEIGHTS.items():
        if draw(st.integers(0, 3)) == 0:
            argv.append(f"{flag}={draw(number_text(*lo_hi))}")
    if draw(st.integers(0, 3)) == 0:
        argv.append("--horizon=" + draw(st.sampled_from(["-1", "0", "1", "5", "20", "10001", "1000000000000",
                                                          "2.5", "x"])))
    if draw(st.integers(0, 3)) == 0:
        argv.append("--estimator=" + draw(st.sampled_from(["foot", "reference", "bogus"])))
    return argv


def _check(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: a usage error, its one line and exit 2
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert code in (0, 1, 2), (code, err)
    if code:
        lines = [line for line in err.splitlines() if line.strip()]
        assert lines and ("error:" in lines[-1]), err
        if code == 1 or not lines[0].startswith("usage:"):
            assert len(lines) == 1, err  # one line, not a report


SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@SETTINGS
@given(machine=machine_files(), argv=options(tuning=False))
def test_check_never_prints_a_traceback(tmp_path, capsys, machine, argv):
    prog = tmp_path / "p.nc"
    prog.write_text(PROGRAM)
    mfile = tmp_path / "m.toml"
    mfile.write_text(machine)
    _check(capsys, ["check", str(prog), "--machine", str(mfile)] + argv)


@SETTINGS
@given(machine=machine_files(), argv=options(), controller=st.sampled_from(["p", "pff", "ccc", "rhc", "rhc", "rhc"]))
def test_run_never_prints_a_traceback(tmp_path, capsys, machine, argv, controller):
    if controller != "rhc":  # tuning flags with another controller: refused (tested once, in test_cli_errors)
        argv = [a for a in argv if a.startswith("--start")]
    prog = tmp_path / "p.nc"
    prog.write_text(PROGRAM)
    mfile = tmp_path / "m.toml"
    mfile.write_text(machine)
    _check(capsys, ["run", str(prog), "--machine", str(mfile), "--controller", controller,
                    "--json", str(tmp_path / "m.json")] + argv)


def test_the_junk_values_are_all_refused_by_some_field():
    # Sanity of the strategy: the junk list is junk for a positive field.
    from contourlab.machine import Machine, MachineError

    for junk in JUNK:
        if junk in ("3",):
            continue
        with pytest.raises(MachineError):
            Machine.from_toml_text(f"[axes.X]\nkv = {junk}\n", name="m", source="m.toml")
    assert math.isfinite(float("1e308"))
