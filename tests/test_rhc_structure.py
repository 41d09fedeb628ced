"""The structure the C++ RHC step exploits, each path against the dense least-squares oracle.

- repeated stage tangents (a straight move): the matrix recursion is skipped and u comes from
  kept factors (then from gains built from them);
- axes whose tangent component is zero over the whole window (a planar contour on a
  three-axis mill, a standing machine) are solved as a separate problem;
- and the switching between those paths as the window moves.
"""

from __future__ import annotations

import numpy as np
import pytest

import oracle as dense
from contourlab import _core
from contourlab.machine import Axis, Machine

REL = 1e-9


def machine(q, seed=0):
    rng = np.random.default_rng(seed)
    axes = []
    for i in range(q):
        tau = 10 ** rng.uniform(-4, -2.5)
        kv = rng.uniform(20, 150)
        axes.append(Axis(name="XYZABC"[i], kp=rng.uniform(0.2, 2.0), design_tau=tau, design_kv=kv, tau=tau, kv=kv))
    return Machine(name="random", axes=tuple(axes), ts=1e-3)


def oracle(m, reference, tangent, p, v, Q, S, R, integral=0.0, z=None, lag=150.0):
    """The independent dense solution (tests/oracle.py) for the settings of make()."""
    return dense.first_input([(a.kp, a.design_tau, a.design_kv) for a in m.axes], m.ts, reference,
                             [dense.unit(t) for t in tangent], p, v, horizon=len(reference) - 1, q=Q, s=S, r=R,
                             lag=lag, integral=integral, feedforward=True, z=z)


def make(**kw):
    """A reference-estimator RHC with a lag weight and the feedforward base, as oracle() has it."""
    return _core.RhcController(estimator="reference", lag=150.0, feedforward=True, **kw)


def close(a, b, rel=REL):
    return np.linalg.norm(a - b) <= rel * max(np.linalg.norm(b), 1e-12)


def line_window(q, rows, start, direction, rng, speed=0.4):
    s = start + speed * np.arange(rows)
    reference = s[:, None] * direction + 5.0
    tangent = np.tile(direction, (rows, 1))
    normal = rng.normal(size=q)
    normal -= direction * (direction @ normal)
    p = reference[0] - 1.5 * direction + 0.05 * normal
    v = 300 * direction + rng.normal(scale=3, size=q)
    return reference, tangent, p, v


@pytest.mark.parametrize("q", [1, 2, 3, 4])
@pytest.mark.parametrize("N", [1, 2, 20])
def test_repeated_tangents_reuse_the_factors(q, N):
    """Along a line every step after the first reuses the factors; each u equals the oracle."""
    rng = np.random.default_rng(10 * q + N)
    m = machine(q, seed=q)
    direction = rng.normal(size=q)
    direction /= np.linalg.norm(direction)
    c = make(horizon=N, q=800.0, s=1500.0, r=0.5)
    c.reset(m.to_core())
    for k in range(6):
        reference, tangent, p, v = line_window(q, N + 1, 0.4 * k, direction, rng)
        u = c.control(p, v, reference, tangent)
        assert close(u, oracle(m, reference, tangent, p, v, 800.0, 1500.0, 0.5)), (k, u)


@pytest.mark.parametrize("q,standing", [(2, (1,)), (3, (2,)), (3, (0, 2)), (3, (1,))])
def test_standing_axes_are_solved_apart(q, standing):
    """Axes with a zero tangent component at every stage: the split problem's u is the whole
    problem's, on a circle through the moving axes (new factors every step) and repeated."""
    rng = np.random.default_rng(q + 7 * len(standing))
    m = machine(q, seed=3)
    moving = [a for a in range(q) if a not in standing]
    N = 15
    c = make(horizon=N, q=1000.0, s=1000.0, r=1.0)
    c.reset(m.to_core())
    for k in range(4):
        phi = 0.02 * (k + np.arange(N + 1))
        reference = np.full((N + 1, q), 3.0)
        tangent = np.zeros((N + 1, q))
        if len(moving) == 1:
            reference[:, moving[0]] = 10 * phi
            tangent[:, moving[0]] = 1.0
        else:
            reference[:, moving[0]], reference[:, moving[1]] = 20 * np.cos(phi), 20 * np.sin(phi)
            tangent[:, moving[0]], tangent[:, moving[1]] = -np.sin(phi), np.cos(phi)
        p = reference[0] + rng.normal(scale=0.1, size=q)
        v = rng.normal(scale=50, size=q)
        u = c.control(p, v, reference, tangent)
        assert close(u, oracle(m, reference, tangent, p, v, 1000.0, 1000.0, 1.0)), (k, u)


def test_standing_axes_with_integral_action():
    rng = np.random.default_rng(4)
    m = machine(3, seed=5)
    N, W = 10, 1e6
    c = make(horizon=N, q=500.0, s=900.0, r=0.8, integral=W)
    c.reset(m.to_core())
    z = np.zeros(3)
    for k in range(4):
        phi = 0.03 * (k + np.arange(N + 1))
        reference = np.column_stack([15 * np.cos(phi), 15 * np.sin(phi), np.full(N + 1, -2.0)])
        tangent = np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(N + 1)])
        p = reference[0] + rng.normal(scale=0.05, size=3)
        v = rng.normal(scale=20, size=3)
        t0 = tangent[0]
        z = z - t0 * (t0 @ z)
        u = c.control(p, v, reference, tangent)
        assert close(u, oracle(m, reference, tangent, p, v, 500.0, 900.0, 0.8, integral=W, z=z), 1e-8), (k, u)
        z = z + m.ts * (np.eye(3) - np.outer(t0, t0)) @ (reference[0] - p)
        np.testing.assert_allclose(c.integrator, z, rtol=1e-12, atol=1e-15)


def test_paths_switch_as_the_window_moves():
    """Line, circle, line again, a standing machine, then 3-D motion: every step right."""
    rng = np.random.default_rng(9)
    m = machine(3, seed=11)
    N = 12
    c = make(horizon=N, q=1000.0, s=1000.0, r=1.0)
    c.reset(m.to_core())
    line = np.array([0.6, 0.8, 0.0])
    windows = []
    for k in range(3):
        windows.append(line_window(3, N + 1, 0.4 * k, line, rng)[:2])
    for k in range(2):
        phi = 0.05 * (k + np.arange(N + 1))
        windows.append((np.column_stack([10 * np.cos(phi), 10 * np.sin(phi), np.zeros(N + 1)]),
                        np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(N + 1)])))
    windows.append(line_window(3, N + 1, 2.0, line, rng)[:2])
    windows.append((np.full((N + 1, 3), 1.0), np.zeros((N + 1, 3))))
    windows.append((np.full((N + 1, 3), 1.0), np.zeros((N + 1, 3))))
    helix = np.array([0.0, 0.6, 0.8])
    windows.append(line_window(3, N + 1, 0.0, helix, rng)[:2])
    held = np.zeros(3)
    for reference, tangent in windows:
        p = reference[0] + rng.normal(scale=0.2, size=3)
        v = rng.normal(scale=40, size=3)
        u = c.control(p, v, reference, tangent)
        # A standing window keeps the last direction of motion (the reference estimator's rule).
        used, held = dense.held_tangents(tangent, held)
        assert close(u, oracle(m, reference, used, p, v, 1000.0, 1000.0, 1.0)), u
