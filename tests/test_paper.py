"""``contourlab paper`` on the real programs: the paper's ratios, the realistic table, files."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("contourlab.gcode")
pytest.importorskip("contourlab.planner")
pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """Run ``contourlab paper --out DIR --json FILE`` once; (exit code, stdout, runs, DIR)."""
    import contextlib
    import io

    from contourlab.cli import main

    out = tmp_path_factory.mktemp("paper")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["paper", "--out", str(out / "figures"), "--json", str(out / "paper.json")])
    runs = json.loads((out / "paper.json").read_text())
    return code, stdout.getvalue(), runs, out / "figures"


def steady(runs, experiment, program, machine, controller, estimator=None, integral=False):
    found = [r for r in runs if r["experiment"] == experiment and r["program"] == f"paper/{program}.nc"
             and r["machine"] == machine and r["controller"] == controller and r["estimator"] == estimator
             and bool(r.get("integral")) == integral]
    assert len(found) == 1, (experiment, program, machine, controller, estimator, integral)
    return found[0]["contour_error_max_steady_mm"]


def test_paper_command_writes_table_figures_and_json(paper):
    code, text, runs, figures = paper
    assert code == 0
    assert "paper experiments" in text and "realistic machine" in text and "weight sweep" in text
    names = sorted(p.name for p in figures.iterdir())
    assert names == ["fig4_line_paper-xy.png", "fig5_line_paper-xy-mismatch.png", "fig6_circle_paper-xy.png",
                     "fig7_circle_paper-xy-mismatch.png", "fig8_weight_sweep.png"]
    for p in figures.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for r in runs:
        assert {"program", "machine", "controller", "estimator", "contour_error_max_steady_mm"} <= set(r)
    paper_runs = [r for r in runs if r["experiment"] == "paper"]
    assert len(paper_runs) == 2 * 2 * 5
    assert {(r["controller"], r["estimator"]) for r in paper_runs} == {
        ("p", None), ("pff", None), ("ccc", None), ("rhc", "reference"), ("rhc", "foot")}


@pytest.mark.parametrize("program,machine", [("line", "paper-xy-mismatch"), ("circle", "paper-xy-mismatch")])
def test_rhc_beats_p_tenfold_on_the_mismatched_experiments(paper, program, machine):
    runs = paper[2]
    p = steady(runs, "paper", program, machine, "p")
    assert p / steady(runs, "paper", program, machine, "rhc", "foot") >= 10


@pytest.mark.parametrize("program,machine", [("line", "paper-xy-mismatch"), ("circle", "paper-xy"),
                                             ("circle", "paper-xy-mismatch")])
def test_rhc_foot_beats_p_a_hundredfold(paper, program, machine):
    runs = paper[2]
    p = steady(runs, "paper", program, machine, "p")
    assert p / steady(runs, "paper", program, machine, "rhc", "foot") >= 100


def test_rhc_foot_beats_pff_tenfold_on_the_mismatched_circle(paper):
    runs = paper[2]
    pff = steady(runs, "paper", "circle", "paper-xy-mismatch", "pff")
    assert pff / steady(runs, "paper", "circle", "paper-xy-mismatch", "rhc", "foot") >= 10


def test_reference_estimator_is_bias_limited_on_circles(paper):
    """DESIGN.md section 4: driving the reference estimate to zero leaves P about r phi^2 / 2
    off the circle: phi = lag / r with the P loops' lag v / (Kp kv) = 13.3 mm, so about 1.8 mm."""
    runs = paper[2]
    lag = 500.0 / (0.5 * 75.0)
    bias = 50.0 * (lag / 50.0) ** 2 / 2
    for machine in ("paper-xy", "paper-xy-mismatch"):
        ref = steady(runs, "paper", "circle", machine, "rhc", "reference")
        assert 0.7 * bias < ref < 1.1 * bias
    # On the mismatched line (no curvature, no bias) it does beat P tenfold.
    assert steady(runs, "paper", "line", "paper-xy-mismatch", "p") / steady(
        runs, "paper", "line", "paper-xy-mismatch", "rhc", "reference") >= 10


def test_realistic_machine_keeps_the_rhc_ahead_and_integral_action_helps(paper):
    runs = paper[2]
    m = "paper-xy-realistic"
    for program in ("line", "circle"):
        p = steady(runs, "realistic", program, m, "p")
        foot = steady(runs, "realistic", program, m, "rhc", "foot")
        with_i = steady(runs, "realistic", program, m, "rhc", "foot", integral=True)
        assert p / foot >= 10
        assert with_i < foot
    # Friction and the step load are constant on the line: integral action removes most of it.
    assert steady(runs, "realistic", "line", m, "rhc", "foot", integral=True) < steady(
        runs, "realistic", "line", m, "rhc", "foot") / 10
