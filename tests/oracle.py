"""An independent formulation of the RHC's finite-horizon problem, for the tests.

Built here from the equations of docs/design.md section 5, not from the package's
``rhc_numpy`` (which mirrors the C++ kernels): the design model is discretised with
``scipy.linalg.expm``, the horizon is simulated forward stage by stage, the residuals of the
cost are read off that simulation, and the problem, affine in the stacked inputs, is found by
probing with unit inputs and solved by ``numpy.linalg.lstsq``. Slow and plain on purpose.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def discretised(tau: float, kv: float, ts: float):
    """The first-order velocity loop tau v' + v = kv Vc with p' = v, exactly under ZOH:
    (A (2x2), B (2,)) for the state [p, v]."""
    a_c = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / tau, kv / tau], [0.0, 0.0, 0.0]])
    e = scipy.linalg.expm(a_c * ts)
    return e[:2, :2], e[:2, 2]


def unit(t):
    n = np.linalg.norm(t)
    return np.asarray(t, float) / n if n > 1e-12 else np.zeros(len(t))


def held_tangents(tangent, held):
    """The reference estimator's tangents: unit, and where a row stands (zero) the last
    direction of motion, starting from ``held``. Returns (rows, the held tangent after row 0)."""
    out = []
    after_first = None
    for i, t in enumerate(tangent):
        t = unit(t)
        if np.linalg.norm(t) > 0:
            held = t
        else:
            t = held
        if i == 0:
            after_first = held
        out.append(np.asarray(t, float))
    return np.array(out), after_first


def first_input(axes, ts, reference, tangent, p, v, *, horizon, q, s, r, lag=0.0, integral=0.0,
                feedforward=False, rc=None, lags=None, z=None):
    """u(k) of the horizon problem (V per axis), as the controller returns it (with f(k)).

    Parameters
    ----------
    axes : list of (kp V/mm, design tau s, design kv (mm/s)/V)
    ts : float, s
    reference : (N+1, q) R(k..k+N), mm
    tangent : (N+1, q) unit (or zero) tangents t(i) of the linearisation points
    p, v : (q,) positions mm, velocities mm/s at step k
    horizon, q, s, r, lag, integral : the tuning (r a number or one per axis)
    feedforward : the base loop adds (R(i+1) - R(i)) / (Ts kv)
    rc : (N+1, q) linearisation points, default the reference
    lags : (N+1,) arc length from rc(i) forward to R(i), mm, default 0
    z : (q,) integrated contour error at step k (already in the normal space), mm s
    """
    n_axes = len(axes)
    N = horizon
    reference = np.asarray(reference, float)[: N + 1]
    tangent = np.asarray(tangent, float)[: N + 1]
    rc = reference if rc is None else np.asarray(rc, float)[: N + 1]
    lags = np.zeros(N + 1) if lags is None else np.asarray(lags, float)[: N + 1]
    z0 = np.zeros(n_axes) if z is None else np.asarray(z, float)
    models = [discretised(tau, kv, ts) for _, tau, kv in axes]
    kp = np.array([a[0] for a in axes])
    kv = np.array([a[2] for a in axes])
    r_axis = np.broadcast_to(np.asarray(r, float), (n_axes,))

    def ff(i):
        return (reference[i + 1] - reference[i]) / (ts * kv) if feedforward else np.zeros(n_axes)

    def residuals(U):
        U = U.reshape(N, n_axes)
        pos, vel, zz = np.array(p, float), np.array(v, float), z0.copy()
        out = []
        for i in range(N + 1):
            t = tangent[i]
            M = np.eye(n_axes) - np.outer(t, t)
            eps = M @ (rc[i] - pos)
            lag_error = t * (t @ (rc[i] + lags[i] * t - pos))
            if i > 0:
                out.append(np.sqrt(s if i == N else q) * eps)
                out.append(np.sqrt(lag) * lag_error)
                if integral > 0:
                    out.append(np.sqrt(integral) * zz)
            if i == N:
                break
            out.append(np.sqrt(r_axis) * U[i])
            command = kp * (reference[i] - pos) + ff(i) + U[i]
            for a, (A, B) in enumerate(models):
                pos[a], vel[a] = A @ [pos[a], vel[a]] + B * command[a]
            zz = zz + ts * eps
        return np.concatenate(out)

    e = residuals(np.zeros(N * n_axes))
    E = np.column_stack([residuals(np.eye(N * n_axes)[j]) - e for j in range(N * n_axes)])
    U, *_ = np.linalg.lstsq(E, -e, rcond=None)
    return U[:n_axes] + ff(0)
