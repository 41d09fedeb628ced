"""Stability of the RHC tuning on a machine: the exact linear closed loop, eigenvalues.

On a straight path (constant tangent t) the receding-horizon controller is a constant linear
state feedback, u = -K [p; v; z] + (terms of the reference only): its value-function matrices
H_i do not depend on the reference. Closing it, together with the P loops, around the
machine's *true* plants (the second-order velocity loops of paper eq. 22, discretised exactly
under zero-order hold, rather than the controller's first-order design model) gives a linear
time-invariant loop whose spectral radius says whether the tuning is stable there. Taking
the worst case over many tangent directions (and the standing machine, t = 0) covers lines
in every direction and, as the tangent turns slowly compared with the loop, arcs.

This is how the core's defaults (``_core.RhcSettings``) were chosen; the tests check them on
every shipped preset. The tuning is given as a :class:`~contourlab.controllers.ControllerSpec`
or a ``_core.RhcSettings``; the base loop's feedforward is an open-loop term of the
reference and does not enter the loop's stability. Effects the linear loop cannot see (encoder quantisation,
saturation, friction, loads) are checked by simulating the paper programs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from . import _core, rhc_numpy
from .machine import Machine

__all__ = ["true_plant", "rhc_gain", "closed_loop_matrix", "spectral_radius", "line_tangents", "stability",
           "stable_effort_weight", "Stability", "STABILITY_LIMIT"]


def _settings(settings, machine=None) -> "_core.RhcSettings":
    """The core's settings from a ControllerSpec (rhc; on ``machine``, whose own tuning fills
    what the spec leaves to the default), a RhcSettings, or None (the defaults, the machine's)."""
    if isinstance(settings, _core.RhcSettings):
        return settings
    if settings is None:
        from .controllers import ControllerSpec

        settings = ControllerSpec("rhc")
    return settings.rhc_settings(machine)


def true_plant(machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """The machine's plants over one control period as the simulation steps them: the RK4
    sub-steps under the held command composed into one linear map (so the check is of the
    loop that is simulated, not of an idealisation of it; computed once per machine, copies
    returned).

    Returns
    -------
    Phi : (3q, 3q) ndarray
        State matrix, states [p_1 v_1 a_1 ... p_q v_q a_q] (mm, mm/s, mm/s^2); a first-order
        plant leaves its third state decoupled and decaying.
    Gamma : (3q, q) ndarray
        Input matrix, per volt of velocity command.
    """
    phi, gam = _true_plant(machine)
    return phi.copy(), gam.copy()


@functools.lru_cache(maxsize=64)
def _true_plant(machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """The simulation's own discretisation: the core composes the RK4 sub-steps of every axis
    into one period map (see true_plant); the loads and Coulomb friction, which do not change
    the loop's stability, are left out."""
    q = machine.n_axes
    core = machine.to_core()
    phi = np.zeros((3 * q, 3 * q))
    gam = np.zeros((3 * q, q))
    for i, axis in enumerate(core.axes):
        params = axis.plant
        params.coulomb_v = params.load_step_v = params.load_sine_v = 0.0
        p, g = _core.plant_period_map(params, core.ts / core.substeps, core.substeps)
        phi[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = p
        gam[3 * i : 3 * i + 3, i] = g
    return phi, gam


def rhc_gain(machine: Machine, settings, tangent) -> np.ndarray:
    """The RHC's linear feedback gain on a straight path with this tangent.

    Parameters
    ----------
    machine : Machine
    settings : ControllerSpec, _core.RhcSettings or None
        The tuning (horizon, q, s, lag, r or r_axis, integral).
    tangent : (q,) array_like
        Path tangent (zero: the machine stands, M = I).

    Returns
    -------
    K : (q, 2q) or (q, 3q) ndarray
        u = -K x + (reference terms), x = [p_1 v_1 ... p_q v_q (z_1 ... z_q)].
    """
    st = _settings(settings, machine)
    a_bar, b, _ = rhc_numpy.closed_loop_model(
        [a.design_tau for a in machine.axes], [a.design_kv for a in machine.axes], [a.kp for a in machine.axes], machine.ts
    )
    nq = machine.n_axes
    horizon = st.horizon
    c, _ = rhc_numpy.stage_output(tangent, np.zeros(nq))
    a_seq = [a_bar] * horizon
    b_seq = b
    w_seq = np.zeros((horizon, 2 * nq))
    c_seq = [c] * (horizon + 1)
    d_seq = np.zeros((horizon + 1, 2 * nq))
    if st.integral > 0:
        a_seq, b_seq, w_seq, c_seq, d_seq = rhc_numpy.augment_integral(a_seq, b, w_seq, c_seq, d_seq, machine.ts)
    # u(k) = -G_0^-1 B^T (H_1 (A_0 x + w_0) + h_1): the state enters through H_1 alone, which
    # the matrix half of the recursion gives (the reference terms do not affect stability).
    qw, sw = rhc_numpy.stage_weights(st.q, st.s, st.lag, nq, st.integral)
    r = st.r if st.r_axis is None else np.asarray(st.r_axis)
    rw = np.diag(np.broadcast_to(np.asarray(r, float), (nq,)))
    c_seq = np.asarray(c_seq)
    h = c_seq[horizon].T @ sw @ c_seq[horizon]
    for i in range(horizon - 1, 0, -1):
        a = np.asarray(a_seq[i])
        hb = h @ b_seq
        h = c_seq[i].T @ qw @ c_seq[i] + a.T @ (h - hb @ np.linalg.solve(rw + b_seq.T @ hb, hb.T)) @ a
        h = 0.5 * (h + h.T)
    return np.linalg.solve(rw + b_seq.T @ h @ b_seq, b_seq.T @ h @ np.asarray(a_seq[0]))


def closed_loop_matrix(machine: Machine, settings, tangent) -> np.ndarray:
    """State matrix of the true plants under the P loops and the RHC on a straight path.

    The state is the plants' [p v a] per axis, plus the controller's integrator z (mm s)
    with integral action (kept in the normal space, z <- M z + Ts M (Rc - P), as the C++
    controller does).
    """
    st = _settings(settings, machine)
    phi, gam = true_plant(machine)
    nq = machine.n_axes
    t = np.asarray(tangent, dtype=float)
    norm = np.linalg.norm(t)
    t = t / norm if norm > 1e-12 else np.zeros(nq)
    m = np.eye(nq) - np.outer(t, t)
    k = rhc_gain(machine, st, t)
    sel = np.zeros((2 * nq, 3 * nq))  # measured [p v] from the plant state
    pos = np.zeros((nq, 3 * nq))
    for i in range(nq):
        sel[2 * i, 3 * i] = 1.0
        sel[2 * i + 1, 3 * i + 1] = 1.0
        pos[i, 3 * i] = 1.0
    kp = np.array([a.kp for a in machine.axes])
    # Vc = -Kp p - K_x [p v] - K_z M z (+ reference terms, which do not affect stability).
    vc_x = -(np.diag(kp) @ pos) - k[:, : 2 * nq] @ sel
    if st.integral <= 0:
        return phi + gam @ vc_x
    vc_z = -k[:, 2 * nq :] @ m
    n = 3 * nq
    out = np.zeros((n + nq, n + nq))
    out[:n, :n] = phi + gam @ vc_x
    out[:n, n:] = gam @ vc_z
    out[n:, :n] = -machine.ts * m @ pos
    out[n:, n:] = m
    return out


def line_tangents(axes: int, directions: int = 24) -> list[np.ndarray]:
    """The tangents the stability check tries: standstill (zero), ``directions`` over half a
    turn in the plane of the first two axes, and with three or more axes every axis, the
    diagonal and the diagonals with one axis reversed."""
    tangents = [np.zeros(axes)]
    if axes == 1:
        tangents.append(np.ones(1))
        return tangents
    for ang in np.linspace(0.0, np.pi, directions, endpoint=False):
        t = np.zeros(axes)
        t[0], t[1] = np.cos(ang), np.sin(ang)
        tangents.append(t)
    if axes >= 3:
        tangents += list(np.eye(axes))
        tangents.append(np.ones(axes) / np.sqrt(axes))
        for i in range(axes):
            t = np.ones(axes)
            t[i] = -1.0
            tangents.append(t / np.sqrt(axes))
    return tangents


def spectral_radius(machine: Machine, settings=None, directions: int = 24, *, worst_tangent: bool = False):
    """Worst spectral radius of the closed loop over :func:`line_tangents`.

    Below 1 the tuning is stable on lines in those directions. The P loops alone set a floor
    of about exp(-Kp kv Ts) (0.963 on the paper's drives) where the RHC leaves the motion
    along the path to them (no lag weight).

    Returns
    -------
    float, or (float, (q,) ndarray) with ``worst_tangent``: the radius and the tangent it
    was found at.
    """
    st = _settings(settings, machine)
    worst, where = 0.0, None
    for t in line_tangents(machine.n_axes, directions):
        ev = np.linalg.eigvals(closed_loop_matrix(machine, st, t))
        rho = float(np.max(np.abs(ev)))
        if rho > worst or where is None:
            worst, where = rho, t
    return (worst, where) if worst_tangent else worst


#: A tuning counts as stable below this spectral radius: a loop at 0.999 or more would take
#: thousands of steps to settle, and rounding in the analysis is far smaller than the margin.
STABILITY_LIMIT = 0.999


@dataclass(frozen=True)
class Stability:
    """The verdict of the linear closed-loop check of an RHC tuning on a machine.

    Attributes
    ----------
    radius : float
        Worst spectral radius over the directions tried.
    tangent : tuple of float
        The direction it was found at (all zeros: the standing machine).
    stable : bool
        radius < :data:`STABILITY_LIMIT`.
    """

    radius: float
    tangent: tuple
    stable: bool

    def direction(self, axis_names: str) -> str:
        """The worst direction in words, e.g. ``along Y`` or ``along (0.5, 0.87, 0)``."""
        t = np.asarray(self.tangent)
        if not np.any(t):
            return "with the machine standing"
        if np.count_nonzero(np.abs(t) > 1e-12) == 1:
            return f"along {axis_names[int(np.argmax(np.abs(t)))]}"
        return "along (" + ", ".join(f"{x:.2g}" for x in t) + ")"


@functools.lru_cache(maxsize=256)
def _stability(machine: Machine, settings_key: tuple) -> Stability:
    st = _core.RhcSettings(**dict(settings_key))
    try:
        with np.errstate(all="ignore"):
            radius, tangent = spectral_radius(machine, st, worst_tangent=True)
    except (np.linalg.LinAlgError, ValueError):
        # Weights so extreme that the recursion or the eigenvalues break down in floating
        # point: no loop built on them can be trusted.
        radius, tangent = math.inf, np.zeros(machine.n_axes)
    if not math.isfinite(radius):
        radius = math.inf
    return Stability(radius, tuple(float(x) for x in tangent), radius < STABILITY_LIMIT)


def _key(st: "_core.RhcSettings") -> tuple:
    fields = {k: getattr(st, k) for k in ("horizon", "q", "s", "lag", "r", "integral")}
    if st.r_axis is not None:
        fields["r_axis"] = tuple(float(x) for x in st.r_axis)
    return tuple(sorted(fields.items()))


def stability(machine: Machine, settings=None) -> Stability:
    """The closed-loop check of a tuning on a machine (cached: runs share it).

    Parameters
    ----------
    machine : Machine
    settings : ControllerSpec (rhc), _core.RhcSettings or None (the defaults)
    """
    return _stability(machine, _key(_settings(settings, machine)))


def stable_effort_weight(machine: Machine, settings=None, limit: float = STABILITY_LIMIT) -> float:
    """The smallest effort weight R (1/V^2, one on every axis) that makes the tuning stable with
    its other weights and horizon, to 10 %: a concrete suggestion for an unstable tuning.
    More effort weight makes the correction gentler, down to the P loops alone (R -> inf), which
    are stable on every valid machine.

    Returns
    -------
    float, or inf when even a very large R does not help (the P loops alone are unstable).
    """
    st = _settings(settings, machine)

    def radius(r):
        trial = _core.RhcSettings(**dict(_key(st)))
        trial.r = r
        trial.r_axis = None
        try:
            with np.errstate(all="ignore"):
                rho = spectral_radius(machine, trial)
        except (np.linalg.LinAlgError, ValueError):
            return math.inf
        return rho if math.isfinite(rho) else math.inf

    hi = max(st.r, 1e-9)
    for _ in range(40):
        if radius(hi) < limit:
            break
        hi *= 10.0
    else:
        return float("inf")
    lo = hi / 10.0
    while hi / lo > 1.1:
        mid = np.sqrt(lo * hi)
        if radius(mid) < limit:
            hi = mid
        else:
            lo = mid
    return float(hi)
