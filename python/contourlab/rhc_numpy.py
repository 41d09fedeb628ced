"""A plain numpy implementation of the receding-horizon LQ contouring controller.

It mirrors the C++ ``RhcController`` (docs/design.md section 5) line by line, without any of its
structure exploited, so that it can serve as the oracle of the correctness tests and as the
baseline of the step-time benchmark. Two solvers of the same finite-horizon problem:

- :func:`rhc_input`: the backward Riccati recursion for the value function
  V_i(x) = x^T H_i x + 2 h_i^T x + const, then u(k) (what the C++ controller does);
- :func:`rhc_input_dense`: the whole problem stacked as one dense weighted least-squares
  problem in the N inputs (:func:`condensed_least_squares`) and solved with
  ``np.linalg.lstsq`` (slow, but obviously right).

The model, for stages i = 0..N (stage 0 is step k):

    x(i+1) = A(i) x(i) + B u(i) + w(i)
    y(i)   = C(i) x(i) + d(i)
    J      = y(N)^T S y(N) + sum_{i=0}^{N-1} [y(i)^T Q y(i) + u(i)^T R u(i)]

With the controller's model, A(i) = Abar = A - B Kp_sel and w(i) = B (Kp R(i) + f(i)) (f the
velocity feedforward of the base loop, or 0), and the output stacks the contour and the lag
error, y = [eps; l] (see :func:`closed_loop_model` and :func:`stage_output`):
eps = M (Rc - P), l = T (Rc + lag t - P), M = I - t t^T, T = t t^T, weighted by
Q = blockdiag(q I, L I) and S = blockdiag(s I, L I) (:func:`stage_weights`); integral action
is the same problem with an augmented state (:func:`augment_integral`).
Units: positions mm, velocities mm/s, inputs V, Q, S and L 1/mm^2, R 1/V^2.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "closed_loop_model",
    "contour_output",
    "stage_output",
    "stage_weights",
    "augment_integral",
    "rhc_input",
    "rhc_input_dense",
    "condensed_least_squares",
    "rhc_problem",
]


def closed_loop_model(tau, kv, kp, ts):
    """The stacked design model with the P loops closed.

    Parameters
    ----------
    tau, kv, kp : (q,) array_like
        Per-axis velocity-loop time constant (s), gain ((mm/s)/V) and P gain (V/mm).
    ts : float
        Control period, s.

    Returns
    -------
    A_bar : (2q, 2q) ndarray
        A - B Kp_sel, states ordered [p_1 v_1 ... p_q v_q].
    B : (2q, q) ndarray
        Input matrix: mm/V rows for positions, (mm/s)/V rows for velocities.
    Kp : (q,) ndarray
        The P gains, V/mm; w(i) = B (Kp * R(i)).
    """
    tau, kv, kp = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (tau, kv, kp))
    q = tau.size
    A = np.zeros((2 * q, 2 * q))
    B = np.zeros((2 * q, q))
    for i in range(q):
        a = np.exp(-ts / tau[i])
        one_minus_a = -np.expm1(-ts / tau[i])
        pv = tau[i] * one_minus_a
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[1.0, pv], [0.0, a]]
        B[2 * i, i] = kv[i] * (ts - pv)
        B[2 * i + 1, i] = kv[i] * one_minus_a
    Ksel = np.zeros((q, 2 * q))
    Ksel[np.arange(q), 2 * np.arange(q)] = kp
    return A - B @ Ksel, B, kp


def contour_output(tangent, rc):
    """C = -M S_p and d = M Rc for one stage, M = I - t t^T (t normalised; zero t: M = I).

    Parameters
    ----------
    tangent : (q,) array_like
        Path tangent at the stage (any length; normalised here).
    rc : (q,) array_like
        The stage's linearisation point Rc, mm.

    Returns
    -------
    C : (q, 2q) ndarray
    d : (q,) ndarray, mm
    """
    t = np.asarray(tangent, dtype=float)
    norm = np.linalg.norm(t)
    t = t / norm if norm > 1e-12 else np.zeros_like(t)
    q = t.size
    M = np.eye(q) - np.outer(t, t)
    C = np.zeros((q, 2 * q))
    C[:, 0::2] = -M
    return C, M @ np.asarray(rc, dtype=float)


def stage_output(tangent, rc, lag=0.0):
    """The stacked output y = [eps; l] = C x + d of one stage.

    eps = M (Rc - P) (contour error) and l = T (Rc + lag t - P) (lag error), with
    M = I - t t^T, T = t t^T.

    Parameters
    ----------
    tangent : (q,) array_like
        Path tangent at the stage (normalised here; zero: M = I, T = 0).
    rc : (q,) array_like
        The stage's linearisation point Rc, mm.
    lag : float
        Arc length from Rc forward to the reference, mm.

    Returns
    -------
    C : (2q, 2q) ndarray
    d : (2q,) ndarray, mm
    """
    C_eps, d_eps = contour_output(tangent, rc)
    t = np.asarray(tangent, dtype=float)
    norm = np.linalg.norm(t)
    t = t / norm if norm > 1e-12 else np.zeros_like(t)
    q = t.size
    T = np.outer(t, t)
    C_lag = np.zeros((q, 2 * q))
    C_lag[:, 0::2] = -T
    d_lag = T @ np.asarray(rc, dtype=float) + lag * t
    return np.vstack([C_eps, C_lag]), np.concatenate([d_eps, d_lag])


def stage_weights(q_weight, s_weight, lag_weight, axes, integral=0.0):
    """Stage and terminal output weights of the stacked output, (2q or 3q square) ndarrays.

    Q = blockdiag(q I, L I) and S = blockdiag(s I, L I), with blockdiag(.., W I) appended for
    the integrators of :func:`augment_integral` when ``integral`` > 0.
    """
    blocks_q = [q_weight, lag_weight] + ([integral] if integral > 0 else [])
    blocks_s = [s_weight, lag_weight] + ([integral] if integral > 0 else [])
    return np.diag(np.repeat(blocks_q, axes)), np.diag(np.repeat(blocks_s, axes))


def rhc_problem(A_bar, B, Kp, reference, tangent, rc=None, lag=None, feedforward_gain=None):
    """Stage sequences of the controller's problem from a reference window.

    Parameters
    ----------
    A_bar, B, Kp : from :func:`closed_loop_model`
    reference : (N+1, q) array_like
        R(k..k+N), mm.
    tangent : (N+1, q) array_like
        Tangents t(k..k+N).
    rc : (N+1, q) array_like, optional
        Linearisation points Rc(k..k+N), mm (default: the reference, the ``reference``
        estimator).
    lag : (N+1,) array_like, optional
        Arc length from Rc(i) forward to R(i), mm (default 0).
    feedforward_gain : (q,) array_like, optional
        1 / (Ts kv) per axis, V/mm, of the base loop's velocity feedforward
        f(i) = (R(i+1) - R(i)) / (Ts kv) (default: none, the paper's P base).

    Returns
    -------
    A_seq : list of N (2q, 2q) ndarrays
    w_seq : (N, 2q) ndarray, mm and mm/s
    C_seq : list of N+1 (2q, 2q) ndarrays (the stacked output, :func:`stage_output`)
    d_seq : (N+1, 2q) ndarray, mm
    """
    reference = np.asarray(reference, dtype=float)
    tangent = np.asarray(tangent, dtype=float)
    rc = reference if rc is None else np.asarray(rc, dtype=float)
    n_stages = reference.shape[0]
    lag = np.zeros(n_stages) if lag is None else np.asarray(lag, dtype=float)
    outputs = [stage_output(tangent[i], rc[i], lag[i]) for i in range(n_stages)]
    C_seq = [c for c, _ in outputs]
    d_seq = np.array([d for _, d in outputs])
    base = Kp[:, None] * reference[:-1].T
    if feedforward_gain is not None:
        base = base + np.asarray(feedforward_gain, dtype=float)[:, None] * np.diff(reference, axis=0).T
    w_seq = (B @ base).T
    return [A_bar] * (n_stages - 1), w_seq, C_seq, d_seq


def augment_integral(A_seq, B, w_seq, C_seq, d_seq, ts):
    """The same problem with the integrated contour error z (mm s) appended to the state.

    z(i+1) = z(i) + ts eps(i), eps(i) the contour rows (the first q) of the stacked output
    C(i) x(i) + d(i); the augmented output is y = [eps; l; z], so give the solvers the
    weights of :func:`stage_weights` with ``integral`` = W.

    Returns
    -------
    A_seq, B, w_seq, C_seq, d_seq of the augmented problem (state [x; z]).
    """
    nx = B.shape[0]
    q = B.shape[1]
    A_aug, w_aug = [], []
    for i, A in enumerate(A_seq):
        Ai = np.zeros((nx + q, nx + q))
        Ai[:nx, :nx] = A
        Ai[nx:, :nx] = ts * np.asarray(C_seq[i])[:q]
        Ai[nx:, nx:] = np.eye(q)
        A_aug.append(Ai)
        w_aug.append(np.concatenate([w_seq[i], ts * np.asarray(d_seq[i])[:q]]))
    B_aug = np.vstack([B, np.zeros((q, q))])
    C_aug, d_aug = [], []
    for i, C in enumerate(C_seq):
        C = np.asarray(C)
        p = C.shape[0]
        Ci = np.zeros((p + q, nx + q))
        Ci[:p, :nx] = C
        Ci[p:, nx:] = np.eye(q)
        C_aug.append(Ci)
        d_aug.append(np.concatenate([d_seq[i], np.zeros(q)]))
    return A_aug, B_aug, np.array(w_aug), C_aug, np.array(d_aug)


def _weight(w, m):
    w = np.asarray(w, dtype=float)
    if w.ndim == 0:
        return float(w) * np.eye(m)
    if w.ndim == 1:
        return np.diag(w)
    return w


def _as_arrays(A_seq, B, w_seq, C_seq, d_seq):
    """The problem's arrays as float arrays, a single closed-loop A broadcast over the N stages."""
    B, w_seq, C_seq, d_seq = (np.asarray(a, dtype=float) for a in (B, w_seq, C_seq, d_seq))
    A_seq = np.asarray(A_seq, dtype=float)
    if A_seq.ndim == 2:
        A_seq = np.broadcast_to(A_seq, (w_seq.shape[0],) + A_seq.shape)
    return A_seq, B, w_seq, C_seq, d_seq


def rhc_input(A_seq, B, w_seq, C_seq, d_seq, Q, S, R, x0):
    """u(k) of the finite-horizon problem by the backward recursion (docs/design.md section 5.3).

    Parameters
    ----------
    A_seq : (N, n, n) array_like, or one (n, n) matrix for every stage
        State matrices A(0..N-1) (the closed-loop Abar for the paper's model).
    B : (n, m) array_like
        Input matrix.
    w_seq : (N, n) array_like
        Affine terms w(0..N-1) (B Kp R(i) for the paper's model).
    C_seq : (N+1, p, n) array_like
        Output matrices C(0..N).
    d_seq : (N+1, p) array_like
        Output offsets d(0..N).
    Q, S : float, (p,) or (p, p) array_like
        Stage and terminal output weights.
    R : float, (m,) or (m, m) array_like
        Input weight (positive definite).
    x0 : (n,) array_like
        State at step k.

    Returns
    -------
    (m,) ndarray
        The first input u(k).
    """
    A_seq, B, w_seq, C_seq, d_seq = _as_arrays(A_seq, B, w_seq, C_seq, d_seq)
    N = w_seq.shape[0]
    p = C_seq.shape[1]
    Qm, Sm, Rm = _weight(Q, p), _weight(S, p), _weight(R, B.shape[1])

    H = C_seq[N].T @ Sm @ C_seq[N]
    h = C_seq[N].T @ Sm @ d_seq[N]
    for i in range(N - 1, 0, -1):
        A, w = A_seq[i], w_seq[i]
        G = Rm + B.T @ H @ B
        K = np.linalg.solve(G, B.T @ H)  # G^-1 B^T H
        g = H @ w + h
        h = C_seq[i].T @ Qm @ d_seq[i] + A.T @ (g - H @ B @ np.linalg.solve(G, B.T @ g))
        H = C_seq[i].T @ Qm @ C_seq[i] + A.T @ (H - H @ B @ K) @ A
        H = 0.5 * (H + H.T)
    G = Rm + B.T @ H @ B
    return -np.linalg.solve(G, B.T @ (H @ (A_seq[0] @ np.asarray(x0, dtype=float) + w_seq[0]) + h))


def condensed_least_squares(A_seq, B, w_seq, C_seq, d_seq, Q, S, R, x0):
    """The finite-horizon problem condensed into one weighted least-squares problem in U.

    The predicted states are affine in the stacked inputs U = [u(0); ...; u(N-1)]:
    x(i) = F_i x0 + f_i + G_i U, so the cost is ||E U + e||^2 with the weighted outputs
    y(1..N) and inputs stacked (y(0) does not depend on U). Its minimiser is the solution of
    the normal equations, the QP  min 1/2 U^T (2 E^T E) U + (2 E^T e)^T U  that a condensed
    QP solver is given. Parameters as :func:`rhc_input`.

    Returns
    -------
    E : (p N + m N, m N) ndarray
    e : (p N + m N,) ndarray
    """
    A_seq, B, w_seq, C_seq, d_seq = _as_arrays(A_seq, B, w_seq, C_seq, d_seq)
    N = w_seq.shape[0]
    n, m = B.shape
    p = C_seq.shape[1]
    Qm, Sm, Rm = _weight(Q, p), _weight(S, p), _weight(R, m)

    def sqrt_psd(W):
        # Symmetric square root, so that y^T W y = ||W^(1/2) y||^2 for PSD weights.
        vals, vecs = np.linalg.eigh(0.5 * (W + W.T))
        return (vecs * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T

    rows_E, rows_e = [], []
    x_const = np.asarray(x0, dtype=float).copy()  # F_i x0 + f_i
    x_lin = np.zeros((n, N * m))  # G_i
    for i in range(N):
        x_const = A_seq[i] @ x_const + w_seq[i]
        x_lin = A_seq[i] @ x_lin
        x_lin[:, i * m : (i + 1) * m] += B
        W = sqrt_psd(Sm if i + 1 == N else Qm)
        C, d = C_seq[i + 1], d_seq[i + 1]
        rows_E.append(W @ C @ x_lin)
        rows_e.append(W @ (C @ x_const + d))
    Wr = sqrt_psd(Rm)
    for i in range(N):
        block = np.zeros((m, N * m))
        block[:, i * m : (i + 1) * m] = Wr
        rows_E.append(block)
        rows_e.append(np.zeros(m))
    return np.vstack(rows_E), np.concatenate(rows_e)


def rhc_input_dense(A_seq, B, w_seq, C_seq, d_seq, Q, S, R, x0, return_all=False):
    """u(k) of the same problem solved as one dense least-squares problem.

    The problem of :func:`condensed_least_squares`, minimised by ``np.linalg.lstsq``.
    Parameters as :func:`rhc_input`.

    Returns
    -------
    (m,) ndarray, or (N, m) ndarray of all inputs with ``return_all``.
    """
    m = np.asarray(B).shape[1]
    E, e = condensed_least_squares(A_seq, B, w_seq, C_seq, d_seq, Q, S, R, x0)
    U, *_ = np.linalg.lstsq(E, -e, rcond=None)
    U = U.reshape(-1, m)
    return U if return_all else U[0]
