"""Exact path geometry through the bindings against independent formulas and brute force."""

import math

import numpy as np
import pytest

from contourlab import _core
from contourlab.geometry import build_path
from contourlab.program import ARC_CCW, ARC_CW, DWELL, LINE, RAPID, Program


def helix_program():
    return Program.from_columns(
        motion=[RAPID, LINE, ARC_CCW, DWELL, ARC_CW],
        start=[[0, 0, 0], [10, 0, 0], [20, 0, 0], [20, 0, 6], [20, 0, 6]],
        end=[[10, 0, 0], [20, 0, 0], [20, 0, 6], [20, 0, 6], [30, 0, 6]],
        center=[[0, 0, 0], [0, 0, 0], [15, 0, 0], [0, 0, 0], [25, 0, 6]],
        normal_axis=[2, 2, 2, 2, 2],
        turns=[0, 0, 1, 0, 0],
        feed=[np.nan, 10, 10, np.nan, 10],
    )


def test_lengths_equal_closed_forms():
    path = build_path(helix_program())
    expected = [10.0, 10.0, math.hypot(2 * 2 * math.pi * 5, 6.0), 0.0, math.pi * 5]
    np.testing.assert_allclose(path.lengths, expected, rtol=1e-14)
    assert path.length == pytest.approx(sum(expected), rel=1e-14)


def test_points_on_the_helix():
    path = build_path(helix_program())
    s = np.linspace(0, path.lengths[2], 101)
    pts = path.points(np.full(101, 2, np.int32), s)
    # Independently: the helix about (15, 0) radius 5, two turns, rising 6 mm.
    frac = s / path.lengths[2]
    phi = 4 * math.pi * frac
    np.testing.assert_allclose(pts[:, 0], 15 + 5 * np.cos(phi), atol=1e-12)
    np.testing.assert_allclose(pts[:, 1], 5 * np.sin(phi), atol=1e-12)
    np.testing.assert_allclose(pts[:, 2], 6 * frac, atol=1e-12)
    tan = path.tangents(np.full(101, 2, np.int32), s)
    np.testing.assert_allclose(np.linalg.norm(tan, axis=1), 1.0, rtol=1e-14)
    d = np.gradient(pts, s, axis=0)
    np.testing.assert_allclose(tan[1:-1], d[1:-1] / np.linalg.norm(d[1:-1], axis=1)[:, None], atol=1e-3)


def test_clockwise_half_circle_goes_below_in_g17():
    path = build_path(helix_program())
    p = path.points(np.array([4], np.int32), np.array([path.lengths[4] / 2]))
    np.testing.assert_allclose(p[0], [25, 5, 6], atol=1e-12)  # CW from (20,0) about (25,0) passes +Y


def test_nearest_point_equals_brute_force():
    path = build_path(helix_program())
    rng = np.random.default_rng(3)
    dense_s = [np.linspace(0, L, 20001) for L in path.lengths]
    dense = np.vstack([path.points(np.full(len(s), i, np.int32), s) for i, s in enumerate(dense_s)])
    for _ in range(50):
        seg = int(rng.integers(0, 5))
        s = rng.uniform(0, path.lengths[seg])
        p = path.points(np.array([seg], np.int32), np.array([s]))[0] + rng.normal(0, 0.3, 3)
        foot = path.nearest(p, seg, s)
        brute = np.min(np.linalg.norm(dense - p, axis=1))
        assert foot.distance == pytest.approx(brute, abs=2e-3)
        assert foot.distance <= brute + 1e-12


def test_bad_arc_is_a_core_error():
    prog = Program.from_columns(motion=[ARC_CCW], start=[[1, 0, 0]], end=[[0, 1, 0]], center=[[1, 0, 0]])
    with pytest.raises(_core.CoreError, match="block 0.*zero radius"):
        build_path(prog)


def test_full_circle_moves_its_plane_axes():
    prog = Program.from_columns(motion=[ARC_CCW], start=[[5, 0, 1]], end=[[5, 0, 1]], center=[[0, 0, 1]],
                                normal_axis=[1])
    assert prog.axes_used == "XZ"  # G18: the arc turns in Z-X, Y stands
