"""The P position loop in the fixed-rate simulation against analytic results."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from contourlab import _core
from contourlab.machine import Machine


def run_core(machine, path, reference, tangent=None, segment=None, arc=None):
    n = reference.shape[0]
    tangent = np.zeros_like(reference) if tangent is None else tangent
    segment = np.zeros(n, dtype=np.int32) if segment is None else segment
    arc = np.zeros(n) if arc is None else arc
    sim = _core.Simulation(machine.to_core(), path, _core.PController(), np.zeros(3))
    sim.reset(reference[0].copy(), 0, 0.0)
    out = sim.run(reference, tangent, segment, arc, n)
    assert not out.status.diverged
    return out.position, out.velocity, out.command, out.contour_error


@pytest.mark.parametrize("preset", ["paper-xy", "paper-xy-mismatch"])
@pytest.mark.parametrize("speed", [50.0, 500.0])
def test_ramp_following_error_is_v_over_kp_kv(preset, speed):
    machine = Machine.preset(preset)
    n = 1500  # 1.5 s: the start transient decays by exp(-56)
    t = np.arange(n) * machine.ts
    direction = np.array([math.cos(math.radians(30)), math.sin(math.radians(30))])
    reference = np.outer(speed * t, direction)
    position, velocity, command, _ = run_core(machine, None, reference)
    for i, axis in enumerate(machine.axes):
        expected = speed * direction[i] / (axis.kp * axis.kv)
        assert reference[-1, i] - position[-1, i] == pytest.approx(expected, rel=1e-9)
        assert velocity[-1, i] == pytest.approx(speed * direction[i], rel=1e-9)


def discrete_p_loop_gain(axis, ts, omega):
    """|P(e^{jwTs}) / R(e^{jwTs})| of the sampled P loop around the exact ZOH-discretised
    second-order plant: an independent prediction of the circle's radius ratio."""
    wn, z, kv = axis.wn, axis.zeta, axis.kv
    a_c = np.array([[0, 1, 0], [0, 0, 1], [0, -wn * wn, -2 * z * wn]], dtype=float)
    b_c = np.array([[0.0], [0.0], [kv * wn * wn]])
    aug = np.zeros((4, 4))
    aug[:3, :3], aug[:3, 3:] = a_c, b_c
    e = expm(aug * ts)
    ad, bd = e[:3, :3], e[:3, 3:]
    c = np.array([[1.0, 0, 0]])
    a_cl = ad - bd @ (axis.kp * c)
    zz = np.exp(1j * omega * ts)
    g = c @ np.linalg.solve(zz * np.eye(3) - a_cl, bd * axis.kp)
    return abs(g[0, 0])


def test_p_loop_radial_error_on_the_paper_circle():
    machine = Machine.preset("paper-xy")
    radius, speed = 50.0, 500.0
    omega = speed / radius
    n = int(round(4 * math.pi / omega / machine.ts))  # two turns; the second is steady
    k = np.arange(n)
    phase = omega * k * machine.ts
    reference = np.column_stack([radius * np.cos(phase), radius * np.sin(phase)])
    tangent = np.column_stack([-np.sin(phase), np.cos(phase)])
    circle = _core.Path([_core.Segment.arc([radius, 0, 0], [radius, 0, 0], [0, 0, 0], 2, False, 1)])
    arc = np.minimum(radius * phase, circle.length)
    position, _, _, contour = run_core(machine, circle, reference, tangent, np.zeros(n, np.int32), arc)
    steady = slice(n // 2, n)
    # The true contour error is the distance to the circle; in steady state constant.
    radial = radius - np.hypot(position[steady, 0], position[steady, 1])
    np.testing.assert_allclose(contour[steady], np.abs(radial), rtol=1e-9, atol=1e-12)
    measured = contour[steady].mean()
    assert contour[steady].max() - contour[steady].min() < 1e-7 * measured
    # Exact prediction of the sampled loop with the second-order plant: equal to 1e-4.
    exact = radius * (1 - discrete_p_loop_gain(machine.axes[0], machine.ts, omega))
    assert measured == pytest.approx(exact, rel=1e-4)
    # The first-order continuous analytic value R (1 - 1/sqrt(1 + (w/K)^2)), K = Kp kv,
    # ignores the velocity loop's lag (~tau) and the hold's half-period delay (Ts/2):
    # together a delay d ~ 0.8 ms that changes |1 + jw/K e^{jwd}| by ~2 (w/K) sin(wd) / 2 ~ 0.4 %
    # of the radius ratio, i.e. ~ 6 % of the 1.7 mm radial error. Allow 10 %.
    gain = machine.axes[0].kp * machine.axes[0].kv
    analytic = radius * (1 - 1 / math.sqrt(1 + (omega / gain) ** 2))
    assert measured == pytest.approx(analytic, rel=0.10)
    assert abs(measured - analytic) > 1e-3 * analytic  # the plant's extra lag is really there


def test_absurdly_long_program_is_refused_before_allocating(tmp_path):
    from contourlab.cli import main

    prog = tmp_path / "dwell.nc"
    prog.write_text("G21\nG4 P100000000\nM2\n")  # a dwell of 100 million seconds
    assert main(["run", str(prog), "--controller", "p"]) == 2
