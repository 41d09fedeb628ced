"""The tests' own formulations of the RHC horizon problem checked against each other and against
closed forms, so that agreeing with them means something (tests/oracle.py).

Three ways to the same first input, none of them the package's ``rhc_numpy``:
- ``oracle.first_input``: expm discretisation, a stage-by-stage forward simulation, the problem
  found by probing with unit inputs, ``lstsq``;
- ``oracle.condensed``: the design closed form of docs/design.md section 3, the textbook
  condensed prediction matrices, the normal equations (state feedback on a straight window);
- by hand, for one stage of two axes, where the optimum is one line of algebra.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import oracle
from contourlab import _core


def random_axes(rng, n):
    return [(rng.uniform(0.2, 2.0), 10 ** rng.uniform(-4, -2.5), rng.uniform(20, 150)) for _ in range(n)]


@pytest.mark.parametrize("tau,kv,ts", [(3e-4, 75.0, 1e-3), (4.5e-4, 112.5, 5e-4), (2e-3, 20.0, 2e-3)])
def test_expm_discretisation_is_the_design_closed_form(tau, kv, ts):
    A, B = oracle.discretised(tau, kv, ts)
    a = math.exp(-ts / tau)
    np.testing.assert_allclose(A, [[1.0, tau * (1 - a)], [0.0, a]], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(B, [kv * (ts - tau * (1 - a)), kv * (1 - a)], rtol=1e-12, atol=1e-15)
    A2, B2 = oracle.design_step(tau, kv, ts)
    np.testing.assert_allclose(A2, A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(B2, B, rtol=1e-12, atol=1e-15)


def test_one_stage_of_two_axes_by_hand():
    """N = 1 along X, no lag weight: only the Y axis's normal error at stage 1 is weighted, so
    u_x = 0 and u_y minimises S (e - b u)^2 + r u^2, e the Y error the P loop alone leaves:
    u_y = S b e / (S b^2 + r)."""
    axes = [(0.5, 3e-4, 75.0), (0.8, 4.5e-4, 112.5)]
    ts, S, r = 1e-3, 2000.0, 0.7
    reference = np.array([[1.0, 2.0], [1.4, 2.0]])
    p, v = np.array([0.7, 2.3]), np.array([310.0, -12.0])
    kp, tau, kv = axes[1]
    a = math.exp(-ts / tau)
    b = kv * (ts - tau * (1 - a))
    y1_without_u = p[1] + tau * (1 - a) * v[1] + b * kp * (reference[0, 1] - p[1])
    e = reference[1, 1] - y1_without_u
    want = np.array([0.0, S * b * e / (S * b * b + r)])
    got = oracle.first_input(axes, ts, reference, [[1.0, 0.0], [1.0, 0.0]], p, v, horizon=1, q=0.0, s=S, r=r)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("seed", range(10))
def test_the_two_formulations_give_the_same_feedback(seed):
    """u(k) is affine in the state on a straight window: its gain, probed from first_input, is
    the condensed form's."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    N = int(rng.choice([1, 2, 5, 12]))
    axes = random_axes(rng, n)
    ts = float(rng.choice([5e-4, 1e-3, 2e-3]))
    t = rng.normal(size=n)
    t = np.zeros(n) if seed == 0 else t / np.linalg.norm(t)
    Q, S, L = 10 ** rng.uniform(0, 4, size=3)
    R = list(10 ** rng.uniform(-2, 1, size=n))
    W = 1e6 if (seed % 2 and N >= 2) else 0.0
    K = oracle.condensed(axes, ts, t, horizon=N, q=Q, s=S, r=R, lag=L, integral=W)
    reference = 5 + np.outer(np.arange(N + 1) * 0.3, t)
    tangent = np.tile(t, (N + 1, 1))

    def u(x):
        return oracle.first_input(axes, ts, reference, tangent, x[:n], x[n : 2 * n], horizon=N, q=Q, s=S, r=R, lag=L,
                                  integral=W, z=x[2 * n :] if W else None)

    x0 = rng.normal(size=K.shape[1])
    u0 = u(x0)
    probed = np.column_stack([-(u(x0 + e) - u0) for e in np.eye(K.shape[1])])
    assert np.abs(K - probed).max() <= 1e-8 * np.abs(probed).max()


@pytest.mark.parametrize("q,integral", [(2, 0.0), (3, 0.0), (3, 1e7), (6, 0.0)])
def test_the_cpp_controller_has_the_condensed_feedback(q, integral):
    """The C++ step's state feedback on a line, probed through the binding, is the condensed
    form's (the gain tuning.closed_loop_matrix closes around the plant)."""
    from contourlab.machine import Axis, Machine

    rng = np.random.default_rng(q)
    axes = random_axes(rng, q)
    m = Machine(name="random", axes=tuple(Axis(name="XYZABC"[i], kp=kp, design_tau=tau, design_kv=kv, tau=tau, kv=kv)
                                          for i, (kp, tau, kv) in enumerate(axes)), ts=1e-3)
    st = _core.RhcSettings(estimator="reference", feedforward=False, integral=integral)
    t = rng.normal(size=q)
    t /= np.linalg.norm(t)
    K = oracle.condensed(axes, m.ts, t, horizon=st.horizon, q=st.q, s=st.s, r=st.r, lag=st.lag, integral=integral)
    reference = 5 + np.outer(np.arange(st.horizon + 1) * 0.3, t)
    tangent = np.tile(t, (st.horizon + 1, 1))

    def u(p, v):
        c = _core.RhcController(st)
        c.reset(m.to_core())
        return c.control(p, v, reference, tangent)

    p0, v0 = reference[0] + rng.normal(scale=0.1, size=q), 300 * t
    u0 = u(p0, v0)
    probed = np.column_stack([-(u(p0 + e, v0) - u0) for e in np.eye(q)] + [-(u(p0, v0 + e) - u0) for e in np.eye(q)])
    np.testing.assert_allclose(probed, K[:, : 2 * q], rtol=1e-6, atol=1e-9 * np.abs(K).max())
