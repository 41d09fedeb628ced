"""``contourlab paper`` on the real programs: the paper's ratios, the realistic table, files."""

from __future__ import annotations

import json

import pytest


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


def steady(runs, experiment, program, machine, label):
    found = [r for r in runs if r["experiment"] == experiment and r["program"] == f"paper/{program}.nc"
             and r["machine"] == machine and r["label"] == label]
    assert len(found) == 1, (experiment, program, machine, label)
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
        assert {"program", "machine", "label", "controller", "estimator", "contour_error_max_steady_mm"} <= set(r)
    paper_runs = [r for r in runs if r["experiment"] == "paper"]
    assert len(paper_runs) == 2 * 2 * 6
    assert {(r["label"], r["controller"], r["estimator"]) for r in paper_runs} == {
        ("p", "p", None), ("pff", "pff", None), ("ccc", "ccc", None), ("rhc-ref/P", "rhc", "reference"),
        ("rhc-foot/P", "rhc", "foot"), ("rhc", "rhc", "foot")}
    # The paper's RHC is the P base with the contour cost; contourlab's adds feedforward and lag.
    paper_rhc = next(r for r in paper_runs if r["label"] == "rhc-foot/P")
    ours = next(r for r in paper_runs if r["label"] == "rhc")
    assert (paper_rhc["lag"], paper_rhc["feedforward"]) == (0.0, False)
    assert ours["lag"] > 0 and ours["feedforward"] is True


@pytest.mark.parametrize("label", ["rhc-foot/P", "rhc"])
@pytest.mark.parametrize("machine", ["paper-xy", "paper-xy-mismatch"])
def test_rhc_is_a_thousand_times_below_p_on_both_circles(paper, machine, label):
    runs = paper[2]
    assert steady(runs, "paper", "circle", machine, "p") / steady(runs, "paper", "circle", machine, label) >= 1000


def test_the_papers_rhc_beats_p_a_thousandfold_on_the_mismatched_line(paper):
    runs = paper[2]
    p = steady(runs, "paper", "line", "paper-xy-mismatch", "p")
    for label in ("rhc-ref/P", "rhc-foot/P"):
        assert p / steady(runs, "paper", "line", "paper-xy-mismatch", label) >= 1000
    assert p / steady(runs, "paper", "line", "paper-xy-mismatch", "rhc") >= 100


def test_rhc_beats_pff_tenfold_on_both_circles(paper):
    runs = paper[2]
    for machine in ("paper-xy", "paper-xy-mismatch"):
        assert steady(runs, "paper", "circle", machine, "pff") / steady(runs, "paper", "circle", machine, "rhc") >= 10


def test_reference_estimator_is_bias_limited_on_circles(paper):
    """docs/design.md section 4.4: driving the reference estimate to zero leaves P about
    r phi^2 / 2 off the circle: phi = lag / r with the P loops' lag v / (Kp kv) = 13.3 mm, so
    about 1.8 mm."""
    runs = paper[2]
    lag = 500.0 / (0.5 * 75.0)
    bias = 50.0 * (lag / 50.0) ** 2 / 2
    for machine in ("paper-xy", "paper-xy-mismatch"):
        ref = steady(runs, "paper", "circle", machine, "rhc-ref/P")
        assert 0.7 * bias < ref < 1.1 * bias


def test_realistic_machine_keeps_the_rhc_ahead_and_integral_action_helps(paper):
    runs = paper[2]
    m = "paper-xy-realistic"
    for program in ("line", "circle"):
        p = steady(runs, "realistic", program, m, "p")
        assert p / steady(runs, "realistic", program, m, "rhc") >= 10
        assert p / steady(runs, "realistic", program, m, "rhc+I") >= 10
    # Friction and the step load are constant on the line: integral action removes most of it.
    assert steady(runs, "realistic", "line", m, "rhc+I") < steady(runs, "realistic", "line", m, "rhc") / 10
