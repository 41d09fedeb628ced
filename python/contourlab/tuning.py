"""Stability of the RHC tuning on a machine: the exact linear closed loop, eigenvalues.

On a straight path (constant tangent t) the receding-horizon controller is a constant linear
state feedback, u = -K [p; v; z] + (terms of the reference only): its value-function matrices
H_i do not depend on the reference. Closing it, together with the P loops, around the
machine's *true* plants (the second-order velocity loops of paper eq. 22, discretised exactly
under zero-order hold, rather than the controller's first-order design model) gives a linear
time-invariant loop whose spectral radius says whether the tuning is stable there. Taking
the worst case over many tangent directions (and the standing machine, t = 0) covers lines
in every direction and, as the tangent turns slowly compared with the loop, arcs.

This is how the defaults in :mod:`contourlab.controllers` were chosen; the tests check them
on every shipped preset. Effects the linear loop cannot see (encoder quantisation,
saturation, friction, loads) are checked by simulating the paper programs.
"""

from __future__ import annotations

import numpy as np

from . import rhc_numpy
from .machine import Machine

__all__ = ["true_plant", "rhc_gain", "closed_loop_matrix", "spectral_radius"]


def _expm(m: np.ndarray) -> np.ndarray:
    # Scaling and squaring with a Taylor series: enough for the small, well-scaled
    # matrices here and keeps scipy out of the package's dependencies.
    norm = np.linalg.norm(m, 1)
    k = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0 else 0
    a = m / (2.0**k)
    term = np.eye(m.shape[0])
    out = term.copy()
    for i in range(1, 30):
        term = term @ a / i
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def true_plant(machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """The machine's plants discretised exactly under zero-order hold over one period.

    Returns
    -------
    Phi : (3q, 3q) ndarray
        State matrix, states [p_1 v_1 a_1 ... p_q v_q a_q] (mm, mm/s, mm/s^2); a first-order
        plant leaves its third state decoupled and decaying.
    Gamma : (3q, q) ndarray
        Input matrix, per volt of velocity command.
    """
    q = machine.q
    n = 3 * q
    a_c = np.zeros((n, n))
    b_c = np.zeros((n, q))
    for i, axis in enumerate(machine.axes):
        j = 3 * i
        a_c[j, j + 1] = 1.0
        if axis.plant_order == 2:
            a_c[j + 1, j + 2] = 1.0
            a_c[j + 2, j + 1] = -axis.wn**2
            a_c[j + 2, j + 2] = -2.0 * axis.zeta * axis.wn
            b_c[j + 2, i] = axis.kv * axis.wn**2
        else:
            a_c[j + 1, j + 1] = -1.0 / axis.tau
            b_c[j + 1, i] = axis.kv / axis.tau
            a_c[j + 2, j + 2] = -1.0 / axis.tau
        # Viscous friction acts like extra velocity-loop damping: v'' gets -kv wn^2 c v.
        if axis.viscous:
            row = j + 2 if axis.plant_order == 2 else j + 1
            gain = axis.kv * (axis.wn**2 if axis.plant_order == 2 else 1.0 / axis.tau)
            a_c[row, j + 1] -= gain * axis.viscous
    aug = np.zeros((n + q, n + q))
    aug[:n, :n] = a_c
    aug[:n, n:] = b_c
    e = _expm(aug * machine.ts)
    return e[:n, :n], e[:n, n:]


def rhc_gain(machine: Machine, horizon: int, q: float, s: float, r, tangent, integral: float = 0.0):
    """The RHC's linear feedback gain on a straight path with this tangent.

    Parameters
    ----------
    machine : Machine
    horizon : int
        N, control steps.
    q, s : float
        Contour-error weights Q and S, 1/mm^2.
    r : float or (q,) array_like
        Control-effort weight(s) R, 1/V^2.
    tangent : (q,) array_like
        Path tangent (zero: the machine stands, M = I).
    integral : float
        Integral weight W, 1/(mm^2 s^2) (0: none).

    Returns
    -------
    K : (q, 2q) or (q, 3q) ndarray
        u = -K x + (reference terms), x = [p_1 v_1 ... p_q v_q (z_1 ... z_q)].
    """
    a_bar, b, kp = rhc_numpy.closed_loop_model(
        [a.design_tau for a in machine.axes], [a.design_kv for a in machine.axes], [a.kp for a in machine.axes], machine.ts
    )
    nq = machine.q
    c, _ = rhc_numpy.contour_output(tangent, np.zeros(nq))
    a_seq = [a_bar] * horizon
    b_seq = b
    w_seq = np.zeros((horizon, 2 * nq))
    c_seq = [c] * (horizon + 1)
    d_seq = np.zeros((horizon + 1, nq))
    qw, sw = q, s
    if integral > 0:
        a_seq, b_seq, w_seq, c_seq, d_seq = rhc_numpy.augment_integral(a_seq, b, w_seq, c_seq, d_seq, machine.ts)
        qw = np.diag([q] * nq + [integral] * nq)
        sw = np.diag([s] * nq + [integral] * nq)
    # The gain is the same at every state: read it off the recursion's u(k), column by column.
    n = b_seq.shape[0]
    u0 = rhc_numpy.rhc_input(a_seq, b_seq, w_seq, c_seq, d_seq, qw, sw, r, np.zeros(n))
    k = np.empty((nq, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        k[:, j] = u0 - rhc_numpy.rhc_input(a_seq, b_seq, w_seq, c_seq, d_seq, qw, sw, r, e)
    return k


def closed_loop_matrix(machine: Machine, horizon: int, q: float, s: float, r, tangent, integral: float = 0.0):
    """State matrix of the true plants under the P loops and the RHC on a straight path.

    The state is the plants' [p v a] per axis, plus the controller's integrator z (mm s)
    when ``integral`` > 0 (kept in the normal space, z <- M z + Ts M (Rc - P), as the C++
    controller does).
    """
    phi, gam = true_plant(machine)
    nq = machine.q
    t = np.asarray(tangent, dtype=float)
    norm = np.linalg.norm(t)
    t = t / norm if norm > 1e-12 else np.zeros(nq)
    m = np.eye(nq) - np.outer(t, t)
    k = rhc_gain(machine, horizon, q, s, r, t, integral)
    sel = np.zeros((2 * nq, 3 * nq))  # measured [p v] from the plant state
    pos = np.zeros((nq, 3 * nq))
    for i in range(nq):
        sel[2 * i, 3 * i] = 1.0
        sel[2 * i + 1, 3 * i + 1] = 1.0
        pos[i, 3 * i] = 1.0
    kp = np.array([a.kp for a in machine.axes])
    # Vc = -Kp p - K_x [p v] - K_z M z (+ reference terms, which do not affect stability).
    vc_x = -(np.diag(kp) @ pos) - k[:, : 2 * nq] @ sel
    if integral <= 0:
        return phi + gam @ vc_x
    vc_z = -k[:, 2 * nq :] @ m
    n = 3 * nq
    out = np.zeros((n + nq, n + nq))
    out[:n, :n] = phi + gam @ vc_x
    out[:n, n:] = gam @ vc_z
    out[n:, :n] = -machine.ts * m @ pos
    out[n:, n:] = m
    return out


def spectral_radius(machine: Machine, horizon: int, q: float, s: float, r, integral: float = 0.0,
                    directions: int = 24) -> float:
    """Worst spectral radius of the closed loop over tangent directions and standstill.

    In the plane of the first two axes ``directions`` tangents are tried over half a turn;
    a machine with three or more axes also gets the diagonals and every axis direction.
    Below 1 the tuning is stable on lines in those directions. The P loops alone set a floor
    of about exp(-Kp kv Ts) (0.963 on the paper's drives): the RHC does not act along the path.

    Returns
    -------
    float
    """
    nq = machine.q
    tangents = [np.zeros(nq)]
    if nq == 1:
        tangents.append(np.ones(1))
    else:
        for ang in np.linspace(0.0, np.pi, directions, endpoint=False):
            t = np.zeros(nq)
            t[0], t[1] = np.cos(ang), np.sin(ang)
            tangents.append(t)
        if nq >= 3:
            tangents += list(np.eye(nq))
            tangents.append(np.ones(nq) / np.sqrt(nq))
            for i in range(nq):
                t = np.ones(nq)
                t[i] = -1.0
                tangents.append(t / np.sqrt(nq))
    worst = 0.0
    for t in tangents:
        ev = np.linalg.eigvals(closed_loop_matrix(machine, horizon, q, s, r, t, integral))
        worst = max(worst, float(np.max(np.abs(ev))))
    return worst
