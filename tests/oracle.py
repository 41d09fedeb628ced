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


# ---------------------------------------------------------------------------------------------
# A second formulation: the condensed prediction form


def design_step(tau: float, kv: float, ts: float):
    """docs/design.md section 3's closed form of the design model under ZOH, for [p, v]:
    a = exp(-Ts/tau), p+ = p + tau (1 - a) v + kv (Ts - tau (1 - a)) Vc, v+ = a v + kv (1 - a) Vc."""
    a = np.exp(-ts / tau)
    return np.array([[1.0, tau * (1 - a)], [0.0, a]]), np.array([kv * (ts - tau * (1 - a)), kv * (1 - a)])


def condensed(axes, ts, tangent, *, horizon, q, s, r, lag=0.0, integral=0.0):
    """The horizon problem on a window with one fixed unit (or zero) tangent, in the textbook
    condensed form: the predicted positions P(i) = Phi_i x0 + sum_j Gamma_ij U_j are stacked
    from the design closed form (not expm, not a stage-by-stage simulation), the cost's
    residuals are written as one linear map of (U, x0, z0), and the first input's state
    feedback is read off the normal equations.

    Returns
    -------
    K : (q, 2q) or (q, 3q) ndarray
        u(k) = -K [p_1..p_q, v_1..v_q, (z_1..z_q)] + (terms of the reference window only).
    """
    n = len(axes)
    N = horizon
    t = unit(tangent) if np.linalg.norm(tangent) > 1e-12 else np.zeros(n)
    M = np.eye(n) - np.outer(t, t)
    T = np.outer(t, t)
    kp = np.array([a[0] for a in axes])
    # The stacked closed P loop, state [p_1..p_q, v_1..v_q]: x+ = Abar x + B u (+ reference terms).
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, n))
    for i, (_, tau, kv) in enumerate(axes):
        a_i, b_i = design_step(tau, kv, ts)
        A[np.ix_([i, n + i], [i, n + i])] = a_i
        B[[i, n + i], i] = b_i
    Sp = np.hstack([np.eye(n), np.zeros((n, n))])
    Abar = A - B @ np.diag(kp) @ Sp
    nx = 2 * n + (n if integral > 0 else 0)
    # Position at stage i as a map of U (n*N) and of the initial state (2n): P_i = Fx_i x0 + Fu_i U.
    Fx = [Sp]
    Fu = [np.zeros((n, n * N))]
    X_x, X_u = np.eye(2 * n), np.zeros((2 * n, n * N))
    for i in range(N):
        X_x = Abar @ X_x
        X_u = Abar @ X_u
        X_u[:, n * i : n * (i + 1)] += B
        Fx.append(Sp @ X_x)
        Fu.append(Sp @ X_u)
    rows_u, rows_x = [], []  # residual = rows_u U + rows_x [x0; z0] + (reference terms)

    def add(weight, W, fu, fx):
        rows_u.append(np.sqrt(weight) * W @ fu)
        rows_x.append(np.sqrt(weight) * W @ fx)

    z_u, z_x = np.zeros((n, n * N)), np.zeros((n, nx))
    if integral > 0:
        z_x[:, 2 * n :] = np.eye(n)
    for i in range(N + 1):
        fx = np.zeros((n, nx))
        fx[:, : 2 * n] = Fx[i]
        if i > 0:
            add(s if i == N else q, -M, Fu[i], fx)  # eps(i) = M (rc - P(i))
            add(lag, -T, Fu[i], fx)  # the lag error t t^T (rc - P(i))
            if integral > 0:
                add(integral, np.eye(n), z_u, z_x)
        if i < N:
            e = np.zeros((n, n * N))
            e[:, n * i : n * (i + 1)] = np.eye(n)
            add(1.0, np.diag(np.sqrt(np.broadcast_to(np.asarray(r, float), (n,)))), e, np.zeros((n, nx)))
            if integral > 0:  # z(i+1) = z(i) + Ts eps(i)
                z_u = z_u + ts * (-M @ Fu[i])
                z_x = z_x + ts * (-M @ fx)
    G = np.vstack(rows_u)
    H = np.vstack(rows_x)
    # min |G U + H x + c|: U = -(G^T G)^-1 G^T (H x + c); u(k) is the first n entries.
    gain = np.linalg.solve(G.T @ G, G.T @ H)
    return gain[:n]
