"""``contourlab bench --quick``: the JSON of docs/design.md section 9.1 and the answers it checks.

Nothing here asserts a time: only that every figure is there, positive, and that the peers
timed against each other computed the same control inputs.
"""

from __future__ import annotations

import json
import math

import pytest

from contourlab.cli import main


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_bench_json_has_every_figure(quick_bench):
    r = quick_bench
    for key in ("rhc_step_us", "numpy_step_us"):
        assert set(r[key]) == {"q2_n20", "q2_n50", "q3_n20"}
        assert all(v > 0 for v in r[key].values())
    assert set(r["realtime_factor"]) >= {"paper_circle_rhc_n20", "long_program_rhc_n20"}
    assert all(v > 0 for v in r["realtime_factor"].values())
    assert r["parse_lines_per_s"] > 0
    assert isinstance(r["machine"], str) and "Eigen" in r["machine"]
    assert set(r["osqp_step_us"]) == {"q2_n20", "q2_n50"}
    pytest.importorskip("osqp")
    assert all(v > 0 for v in r["osqp_step_us"].values())
    pytest.importorskip("gcodeparser")
    assert r["gcodeparser_lines_per_s"] > 0


def test_bench_peers_agree(quick_bench):
    checks = quick_bench["checks"]
    assert max(checks["numpy_max_rel_diff"].values()) < 1e-9
    pytest.importorskip("osqp")
    assert max(checks["osqp_max_abs_diff_v"].values()) < 1e-6


def test_bench_table_survives_missing_figures():
    from contourlab import bench

    text = bench.format_report({
        "machine": "m", "rhc_step_us": {"q2_n20": 1.0, "q2_n50": 2.0, "q3_n20": 3.0},
        "rhc_step_line_us": {"q2_n20": 0.5, "q2_n50": 1.0, "q3_n20": 1.5},
        "numpy_step_us": {"q2_n20": 500.0, "q2_n50": 900.0, "q3_n20": 600.0},
        "osqp_step_us": {"q2_n20": None, "q2_n50": None},
        "ratios": {"numpy_over_rhc": {"q2_n20": 500.0, "q2_n50": 450.0, "q3_n20": 200.0},
                   "osqp_over_rhc_line": {"q2_n20": None, "q2_n50": None},
                   "osqp_over_rhc": {"q2_n20": None, "q2_n50": None}, "parse_over_gcodeparser": None},
        "checks": {"numpy_max_rel_diff": {"q2_n20": 1e-12}, "osqp_max_abs_diff_v": {}, "osqp_iterations": {}},
        "realtime_detail": {"paper_circle_rhc_n20": {"factor": 600.0, "steps": 10, "wall_time_s": math.nan}},
        "parse_lines": 10, "parse_lines_per_s": 1e5, "gcodeparser_lines_per_s": None,
        "threads": {"speedup": 1.8, "cpu_per_wall": 1.9}, "notes": ["osqp is not installed"],
    })
    assert "500x" in text and "n/a" in text and "note: osqp is not installed" in text
