"""The machine's optional effects, each against what it must do to the arrays of a run.

Under P control the command is Vc = Kp (R - p_measured), so the position the loop measured is
R - Vc / Kp, recovered here from the run's arrays: the encoder's quantisation shows as the step
of those positions, the sensor noise as their difference from the true position. Saturation is
the command's clip at +-V; viscous and Coulomb friction are the extra command a ramp needs, in
closed form.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from contourlab import ControllerSpec, Machine, plan, simulate
from contourlab.program import ARC_CCW, LINE, Program

KP, KV = 0.5, 75.0  # the paper's drives


def machine(**axis_fields):
    """The paper's X-Y table with these fields on both axes (following-error checks off, so that
    effects that make the axes lag far are simulated to the end)."""
    m = Machine.preset("paper-xy")
    fields = dict(ferror=math.inf, min_ferror=math.inf) | axis_fields
    return m.replace(axes=tuple(dataclasses.replace(a, **fields) for a in m.axes), end_tolerance=1e4)


def circle(radius=20.0, feed=200.0):
    s = np.array([radius, 0.0, 0.0])
    return Program.from_columns(filename="circle", motion=[ARC_CCW], start=[s], end=[s], center=[np.zeros(3)],
                                feed=[feed])


def line(length=600.0, feed=500.0, angle=0.5):
    z = np.zeros(3)
    end = length * np.array([math.cos(angle), math.sin(angle), 0.0])
    return Program.from_columns(filename="line", motion=[LINE], start=[z], end=[end], feed=[feed])


def measured(run):
    """The positions the P loop measured, from its command: R - Vc / Kp."""
    return run.reference - run.command / KP


def test_encoder_quantisation_is_the_step_of_the_measured_positions():
    resolution = 1.0 / 1200.0
    run = simulate(plan(circle(), machine(encoder_resolution=resolution)), ControllerSpec("p"))
    seen = measured(run)
    counts = seen / resolution
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)  # on the encoder's grid
    # and the nearest count to the true position, always
    np.testing.assert_allclose(seen, resolution * np.round(run.position / resolution), rtol=0, atol=1e-9)
    assert np.abs(seen - run.position).max() <= resolution / 2 + 1e-9
    assert np.abs(seen - run.position).max() > 0.4 * resolution  # it does quantise
    ideal = simulate(plan(circle(), machine()), ControllerSpec("p"))
    np.testing.assert_allclose(measured(ideal), ideal.position, rtol=0, atol=1e-9)  # without: exact


def test_sensor_noise_has_the_standard_deviation_asked_for_and_its_seed():
    sigma = 2e-3
    m = machine(noise_std=sigma).replace(seed=3)
    run = simulate(plan(circle(feed=50.0), m), ControllerSpec("p"))
    noise = measured(run) - run.position
    n = noise.shape[0]
    assert n > 2000
    for axis in range(2):
        e = noise[:, axis]
        assert abs(e.mean()) < 4 * sigma / math.sqrt(n)
        assert e.std() == pytest.approx(sigma, rel=4 / math.sqrt(2 * n))
        assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 4 / math.sqrt(n)  # white
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 4 / math.sqrt(n)  # independent axes
    again = simulate(plan(circle(feed=50.0), m), ControllerSpec("p"))
    np.testing.assert_array_equal(again.command, run.command)  # the seed makes it repeatable
    other = simulate(plan(circle(feed=50.0), m.replace(seed=4)), ControllerSpec("p"))
    assert not np.array_equal(other.command, run.command)


@pytest.mark.parametrize("name", ["p", "pff", "ccc", "rhc"])
def test_saturation_is_the_clip_of_the_command(name):
    limit = 3.0  # V: the 500 mm/s ramp needs 6.7 V of P command
    run = simulate(plan(line(), machine(command_limit=limit)), ControllerSpec(name))
    assert np.abs(run.command).max() == pytest.approx(limit, rel=1e-12)
    assert run.metrics.command_max_v == pytest.approx(limit, rel=1e-12)
    if name == "p":
        np.testing.assert_array_equal(run.command, np.clip(KP * (run.reference - run.position), -limit, limit))
    # Saturated, each axis's velocity settles at kv times the command it gets: the drive ran at
    # the clipped command, not the asked-for one.
    late = slice(len(run.t) // 2 - 100, len(run.t) // 2)
    clipped = np.isclose(np.abs(run.command[late]), limit, rtol=1e-12, atol=0)  # rhc's box: to rounding
    assert clipped[:, 0].all()
    np.testing.assert_allclose(run.velocity[late, 0], KV * run.command[late, 0], rtol=1e-6)


def test_viscous_friction_is_the_extra_command_of_the_ramp():
    """A drive with viscous friction c (V per mm/s) needs Vc = v (1/kv + c) to run at v, so P
    control lags the ramp by v (1/kv + c) / Kp along the line."""
    c, v = 0.002, 500.0
    run = simulate(plan(line(feed=v), machine(viscous=c)), ControllerSpec("p"))
    lag = v * (1 / KV + c) / KP  # 15.33 mm, against 13.33 without
    np.testing.assert_allclose(np.linalg.norm(run.tracking_error[600:1150], axis=1), lag, rtol=1e-6)
    speed = np.linalg.norm(run.velocity[600:1150], axis=1)
    np.testing.assert_allclose(speed, v, rtol=1e-6)


def test_coulomb_friction_is_a_constant_extra_command_against_the_motion():
    """Coulomb friction f (V) along each axis's motion: each axis lags by (v_i / kv + f) / Kp."""
    f, v, angle = 0.2, 500.0, 0.5
    run = simulate(plan(line(feed=v, angle=angle), machine(coulomb=f)), ControllerSpec("p"))
    speeds = v * np.array([math.cos(angle), math.sin(angle)])
    np.testing.assert_allclose(run.tracking_error[600:1150], np.tile((speeds / KV + f) / KP, (550, 1)), rtol=1e-6)


def test_a_step_load_is_an_offset_of_load_over_kp_at_standstill():
    load = 0.3
    m = machine(load_step=load, load_step_time=0.0)
    z = np.zeros(3)
    program = Program.from_columns(filename="short", motion=[LINE], start=[z], end=[(1.0, 0, 0)], feed=[10.0])
    run = simulate(plan(program, m), ControllerSpec("p"), settle_s=1.0)
    # At rest at the end, the drive must push load / Kp of position error: the load opposes +V.
    np.testing.assert_allclose(run.tracking_error[-1], load / KP, rtol=1e-6)
