"""Feed planning: from a :class:`~contourlab.program.Program` and a machine to the sampled reference.

The planner turns every block into a speed profile along the exact path (DESIGN.md section 6):

* programmed speed: F (mm/s) for G1/G2/G3, ``length / block_time`` for G93 inverse time,
  the machine's rapid rate for G0; F above ``machine.max_feed`` is clamped (one warning);
* per-axis velocity, acceleration (and, for S-curves, jerk) limits projected onto each move's
  direction; arcs use the worst case over the arc (the plane's axes) and a centripetal limit;
* corner speeds by junction deviation (as grbl), rest at the program start and end, at dwells
  and at M0/M1 stops;
* look-ahead over the whole program: a backward then a forward pass, so that every block's
  entry and exit speeds are reachable within the block;
* trapezoidal profiles, or jerk-limited S-curve profiles when ``machine.profile == "scurve"``.

The continuous profile of the whole program is then sampled at ``t_k = k Ts`` in chunks
(:meth:`PlannedPath.samples`): a sample's block is found by binary search over the block end
times and its arc length by the block's closed-form profile; the point itself comes from the
C++ path geometry, so every sample lies exactly on the programmed path.

Everything per block is a compact numpy column (no per-block Python objects), so programs of
millions of blocks plan in seconds and in bounded memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from . import _core
from .errors import GCodeError
from .geometry import build_path
from .machine import Machine
from .program import ARC_CCW, ARC_CW, AXIS_NAMES, DWELL, LINE, RAPID, STOP, Program

#: Share of the plane axes' acceleration an arc may spend on centripetal acceleration, and the
#: share left for speeding up or slowing down along it. 0.8² + 0.6² = 1, so the in-plane
#: acceleration vector (tangential and centripetal at right angles) never exceeds the axis
#: limit, and neither does any axis component of it, even while an arc's speed changes.
CENTRIPETAL_SHARE = 0.8
TANGENTIAL_SHARE = 0.6

_BISECTION_STEPS = 60  # halves [max(v0, v1), cap] below 1e-18 of its width: exact in float64


@dataclass
class Samples:
    """One chunk of the sampled reference, samples ``step0 .. step0 + n - 1``.

    Attributes
    ----------
    step0 : int
        Index k of the first sample (its time is ``step0 * Ts``).
    t : (n,) float64
        Sample times ``k Ts``, s.
    reference : (n, q) float64
        Axis position commands R(k), mm, in the machine's axis order (column i is path
        coordinate ``machine.path_coordinates[i]``; zero for an axis without one).
    tangent : (n, q) float64
        Unit path tangent at the sample, projected the same way; the zero vector while the
        machine stands (dwells, stops, zero-length blocks, after the program's end).
    segment : (n,) int32
        Block index of the sample (the path segment it lies on).
    arc : (n,) float64
        Arc length within that block, mm.
    feed : (n,) float64
        Path speed, mm/s.
    """

    step0: int
    t: np.ndarray
    reference: np.ndarray
    tangent: np.ndarray
    segment: np.ndarray
    arc: np.ndarray
    feed: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass
class PlannedPath:
    """A program's planned feed: per-block speed profiles and the sampler over them.

    Per-block arrays have one entry per program block (length ``len(program)``); blocks that
    do not move (dwells, stops, zero-length moves) have zero speeds and ramp/cruise times.

    Attributes
    ----------
    program : Program
        The program planned.
    machine : Machine
        The machine it was planned for.
    path : contourlab._core.Path
        Exact path geometry, one segment per block.
    cycle_time_s : float
        ``n_steps * machine.ts``, s: the time the sampled reference spans, dwells included.
    n_steps : int
        Number of samples, at ``t_k = k Ts`` for ``k = 0 .. n_steps - 1``; the last one is at
        the program's final position (zero for an empty program).
    warnings : list of str
        The program's warnings, then the planner's (clamped feeds).
    length : (n,) float64
        Block length, mm.
    max_speed : (n,) float64
        Highest speed the block may run at (programmed feed, rapid rate, axis velocity
        limits, centripetal limit), mm/s.
    accel : (n,) float64
        Path acceleration limit of the block (axis limits projected), mm/s² (inf: none).
    jerk : (n,) float64
        Path jerk limit of the block, mm/s³ (inf for trapezoidal profiles).
    entry_speed, peak_speed, exit_speed : (n,) float64
        Planned speed at the block's start, its highest, and at its end, mm/s.
    ramp_up_s, cruise_s, ramp_down_s : (n,) float64
        Durations of the block's speed-up, constant-speed and slow-down phases, s.
    block_start_s, block_duration_s : (n,) float64
        When the block starts and how long it lasts (dwells: the dwell time), s.
    duration_s : float
        End time of the continuous profile, s (``cycle_time_s`` rounds it up to samples).
    """

    program: Program
    machine: Machine
    path: _core.Path
    cycle_time_s: float
    n_steps: int
    warnings: list[str]
    length: np.ndarray
    max_speed: np.ndarray
    accel: np.ndarray
    jerk: np.ndarray
    entry_speed: np.ndarray
    peak_speed: np.ndarray
    exit_speed: np.ndarray
    ramp_up_s: np.ndarray
    cruise_s: np.ndarray
    ramp_down_s: np.ndarray
    block_start_s: np.ndarray
    block_duration_s: np.ndarray
    duration_s: float
    _block_end_s: np.ndarray = field(repr=False, default=None)
    _moving: np.ndarray = field(repr=False, default=None)

    @property
    def feed_length_mm(self) -> float:
        """Total length of the feed moves (G1, G2, G3), mm."""
        m = self.program.motion
        return float(self.length[(m == LINE) | (m == ARC_CW) | (m == ARC_CCW)].sum())

    @property
    def rapid_length_mm(self) -> float:
        """Total length of the rapid moves (G0), mm."""
        return float(self.length[self.program.motion == RAPID].sum())

    def samples(self, chunk_steps: int = 65536) -> Iterator[Samples]:
        """The sampled reference, in consecutive chunks covering ``k = 0 .. n_steps - 1``.

        Parameters
        ----------
        chunk_steps : int
            Samples per chunk (the last chunk may be shorter); memory use is proportional to it.

        Yields
        ------
        Samples
            Chunks in order; ``step0`` of each is the previous one's plus its length.
        """
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        for k0 in range(0, self.n_steps, chunk_steps):
            yield self.sample_range(k0, min(k0 + chunk_steps, self.n_steps))

    def sample_range(self, start: int, stop: int) -> Samples:
        """Samples ``k = start .. stop - 1``; samples past the end hold the final position.

        Asking for ``stop > n_steps`` is allowed so that a receding-horizon controller can see
        ``N`` samples beyond its chunk: those samples stand at the final position with zero
        feed and zero tangent, their times keep advancing by Ts.

        Parameters
        ----------
        start, stop : int
            Sample index range, ``0 <= start <= stop``.

        Returns
        -------
        Samples
        """
        if not 0 <= start <= stop:
            raise ValueError(f"bad sample range [{start}, {stop})")
        q = self.machine.q
        k = np.arange(start, stop, dtype=np.int64)
        t = k * self.machine.ts
        n = k.shape[0]
        nblocks = len(self.program)
        if nblocks == 0:
            z = np.zeros(n)
            return Samples(start, t, np.zeros((n, q)), np.zeros((n, q)), np.zeros(n, np.int32), z, z.copy())

        block = np.searchsorted(self._block_end_s, t, side="right")
        # The last sample is the final position by definition, whatever rounding put t there.
        block[k >= self.n_steps - 1] = nblocks
        segment = np.minimum(block, nblocks - 1).astype(np.int32)
        arc = np.zeros(n)
        feed = np.zeros(n)
        done = block >= nblocks
        arc[done] = self.length[nblocks - 1]

        inside = ~done
        moving = np.zeros(n, dtype=bool)
        moving[inside] = self._moving[block[inside]]
        if moving.any():
            i = block[moving]
            tau = t[moving] - self.block_start_s[i]
            s, v = _evaluate_profiles(
                tau,
                self.entry_speed[i], self.peak_speed[i], self.exit_speed[i],
                self.accel[i], self.jerk[i],
                self.ramp_up_s[i], self.cruise_s[i], self.ramp_down_s[i],
            )
            # Rounding can push s a hair past either end; the path parameter stays in the block.
            arc[moving] = np.clip(s, 0.0, self.length[i])
            feed[moving] = v

        points = self.path.points(segment, arc)
        tangents = self.path.tangents(segment, arc)
        tangents[~moving] = 0.0
        reference = np.zeros((n, q))
        tangent = np.zeros((n, q))
        for col, pc in enumerate(self.machine.path_coordinates):
            if pc >= 0:
                reference[:, col] = points[:, pc]
                tangent[:, col] = tangents[:, pc]
        return Samples(start, t, reference, tangent, segment, arc, feed)


def plan(program: Program, machine: Machine) -> PlannedPath:
    """Plan the feed of a program on a machine (DESIGN.md section 6).

    Parameters
    ----------
    program : Program
        Parsed program: positions mm, feeds mm/s, inverse times and dwells s.
    machine : Machine
        Axis limits (mm/s, mm/s², mm/s³), rapid rate and maximum feed (mm/s), junction
        deviation (mm), profile kind and control period Ts (s).

    Returns
    -------
    PlannedPath
        Per-block profiles and the sampler.

    Raises
    ------
    GCodeError
        A block moves an axis the machine lacks, or a feed move has no positive feed rate;
        file and line are the block's, column 1.
    """
    n = len(program)
    path = build_path(program)
    warnings = list(program.warnings)
    ts = machine.ts
    if n == 0:
        z = np.zeros(0)
        return PlannedPath(
            program, machine, path, 0.0, 0, warnings, z, z, z, z, z, z, z, z, z, z, z, z, 0.0,
            _block_end_s=z, _moving=np.zeros(0, dtype=bool),
        )

    _check_axes(program, machine)
    motion = program.motion
    length = np.asarray(path.lengths, dtype=np.float64)
    is_arc = (motion == ARC_CW) | (motion == ARC_CCW)
    is_feed = (motion == LINE) | is_arc
    moving = (motion <= ARC_CCW) & (length > 0)

    programmed = _programmed_speed(program, machine, length, is_feed, moving, warnings)

    idx = np.flatnonzero(moving)
    m = idx.shape[0]
    cap_m, accel_m, jerk_m = _block_limits(program, machine, path, idx, length, is_arc, programmed)

    max_speed = np.zeros(n)
    accel = np.full(n, np.inf)
    jerk = np.full(n, np.inf)
    entry = np.zeros(n)
    peak = np.zeros(n)
    exit_ = np.zeros(n)
    ramp_up = np.zeros(n)
    cruise = np.zeros(n)
    ramp_down = np.zeros(n)
    if m:
        junction = _junction_limits(program, machine, path, idx, length, cap_m)
        if np.isinf(jerk_m).all():
            junction = _look_ahead_trapezoid(junction, length[idx], accel_m)
        else:
            junction = _look_ahead_scurve(junction, length[idx], accel_m, jerk_m)
        v0, v1 = junction[:-1], junction[1:]
        vp, t1, tc, t2 = _block_profiles(length[idx], v0, v1, cap_m, accel_m, jerk_m)
        max_speed[idx], accel[idx], jerk[idx] = cap_m, accel_m, jerk_m
        entry[idx], peak[idx], exit_[idx] = v0, vp, v1
        ramp_up[idx], cruise[idx], ramp_down[idx] = t1, tc, t2

    duration = ramp_up + cruise + ramp_down
    is_dwell = motion == DWELL
    duration[is_dwell] = np.maximum(program.dwell[is_dwell], 0.0)
    block_end = np.cumsum(duration)
    block_start = np.empty(n)
    block_start[0] = 0.0
    block_start[1:] = block_end[:-1]
    total = float(block_end[-1])
    # Samples k = 0..K with K Ts >= total: the last sample is at (or just past) the final
    # position; the 1e-9 keeps a total that is a whole number of periods from gaining a sample.
    n_steps = int(math.ceil(total / ts - 1e-9)) + 1 if total > 0 else 1

    return PlannedPath(
        program=program,
        machine=machine,
        path=path,
        cycle_time_s=n_steps * ts,
        n_steps=n_steps,
        warnings=warnings,
        length=length,
        max_speed=max_speed,
        accel=accel,
        jerk=jerk,
        entry_speed=entry,
        peak_speed=peak,
        exit_speed=exit_,
        ramp_up_s=ramp_up,
        cruise_s=cruise,
        ramp_down_s=ramp_down,
        block_start_s=block_start,
        block_duration_s=duration,
        duration_s=total,
        _block_end_s=block_end,
        _moving=moving,
    )


# --------------------------------------------------------------------------------------------
# Per-block limits


def _check_axes(program: Program, machine: Machine) -> None:
    """Raise GCodeError at the first block that moves an axis (X, Y, Z) the machine lacks."""
    have = set(machine.path_coordinates)
    missing = [c for c in range(3) if c not in have]
    if not missing:
        return
    motion = program.motion
    delta = program.end - program.start
    is_arc = (motion == ARC_CW) | (motion == ARC_CCW)
    for c in missing:
        moves = (motion <= ARC_CCW) & (delta[:, c] != 0)
        # An arc sweeps its two plane axes even when it ends where it starts (a full circle).
        moves |= is_arc & (program.normal_axis != c)
        hits = np.flatnonzero(moves)
        if hits.size:
            i = int(hits[0])
            raise GCodeError(
                f"program moves {AXIS_NAMES[c]} but machine {machine.name!r} has axes {machine.axis_names}",
                file=program.filename,
                line=int(program.line[i]),
                column=1,
            )


def _programmed_speed(program, machine, length, is_feed, moving, warnings) -> np.ndarray:
    """Programmed path speed of every block, mm/s: F, G93 length/time, or the rapid rate."""
    n = len(program)
    speed = np.zeros(n)
    speed[program.motion == RAPID] = machine.rapid_rate
    inverse = is_feed & np.isfinite(program.block_time)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed[inverse] = length[inverse] / program.block_time[inverse]
    per_minute = is_feed & ~inverse
    speed[per_minute] = program.feed[per_minute]
    bad = is_feed & moving & ~(speed > 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "inverse time" if inverse[i] else "feed rate"
        raise GCodeError(
            f"feed move without a positive {what} (got {speed[i]:g} mm/s)",
            file=program.filename, line=int(program.line[i]), column=1,
        )
    over = is_feed & moving & (speed > machine.max_feed)
    if over.any():
        first = int(np.flatnonzero(over)[0])
        warnings.append(
            f"{int(over.sum())} block(s) program a feed above machine {machine.name!r}'s max_feed "
            f"{machine.max_feed * 60:g} mm/min (first at line {int(program.line[first])}: "
            f"{speed[first] * 60:g} mm/min); clamped to max_feed"
        )
        speed[over] = machine.max_feed
    return speed


def _axis_limit(weights: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Path limit ``min_i limit_i / w_i`` over axes, inf where no weighted axis is limited.

    ``weights`` (m, 3) are the axes' shares of the path quantity (|tangent component|),
    ``limits`` (3,) the axis limits (inf for no limit or an absent axis).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        load = (weights / limits).max(axis=1)  # per unit path quantity, the busiest axis
        return 1.0 / load


def _block_limits(program, machine, path, idx, length, is_arc, programmed):
    """Speed cap (mm/s), path acceleration (mm/s²) and jerk (mm/s³) limits of moving blocks."""
    vmax = np.full(3, np.inf)
    amax = np.full(3, np.inf)
    jmax = np.full(3, np.inf)
    for a in machine.axes:
        if a.path_coordinate >= 0:
            vmax[a.path_coordinate] = a.max_velocity
            amax[a.path_coordinate] = a.max_acceleration
            jmax[a.path_coordinate] = a.max_jerk
    scurve = machine.profile == "scurve"

    m = idx.shape[0]
    seg = idx.astype(np.int32)
    L = length[idx]
    arc = is_arc[idx]
    # Lines: the tangent is constant, each axis carries |t_i| of the path speed/accel/jerk.
    weights = np.abs(path.tangents(seg, np.zeros(m)))
    accel_weights = weights.copy()
    cap = np.minimum(programmed[idx], _axis_limit(weights, vmax))
    centripetal = np.full(m, np.inf)
    if arc.any():
        a_idx = idx[arc]
        normal = program.normal_axis[a_idx].astype(np.int64)
        rows = np.arange(a_idx.shape[0])
        in_plane = np.arange(3)[None, :] != normal[:, None]
        rise = np.abs(program.end[a_idx, normal] - program.start[a_idx, normal])
        La = L[arc]
        cos_pitch = np.sqrt(np.maximum(La * La - rise * rise, 0.0)) / La
        sin_pitch = rise / La
        # Worst case over the arc: the tangent's in-plane part turns, so each plane axis may
        # carry all of it (cos pitch); the normal axis carries the constant helix rise.
        w = np.where(in_plane, cos_pitch[:, None], 0.0)
        w[rows, normal] = sin_pitch
        weights[arc] = w
        wa = np.where(in_plane, cos_pitch[:, None] / TANGENTIAL_SHARE, 0.0)
        wa[rows, normal] = sin_pitch
        accel_weights[arc] = wa
        cap[arc] = np.minimum(programmed[a_idx], _axis_limit(w, vmax))
        # Smallest radius of the arc (a spiral's start and end radii differ a little).
        rel_s = program.start[a_idx] - program.center[a_idx]
        rel_e = program.end[a_idx] - program.center[a_idx]
        rel_s[rows, normal] = 0.0
        rel_e[rows, normal] = 0.0
        radius = np.minimum(np.linalg.norm(rel_s, axis=1), np.linalg.norm(rel_e, axis=1))
        plane_accel = np.where(in_plane, amax[None, :], np.inf).min(axis=1)
        plane_jerk = np.where(in_plane, jmax[None, :], np.inf).min(axis=1)
        # v² / r <= share * a: the centripetal acceleration stays in its budget.
        limit = np.sqrt(CENTRIPETAL_SHARE * plane_accel * radius)
        if scurve:
            # Uniform circular motion has jerk v³ / r²: keep it within the same share.
            limit = np.minimum(limit, np.cbrt(CENTRIPETAL_SHARE * plane_jerk * radius * radius))
        centripetal[arc] = limit
    cap = np.minimum(cap, centripetal)
    accel = _axis_limit(accel_weights, amax)
    jerk = _axis_limit(accel_weights, jmax) if scurve else np.full(m, np.inf)
    return cap, accel, jerk


def _junction_limits(program, machine, path, idx, length, cap):
    """Speed limit at every junction of consecutive moving blocks, mm/s, with rest at both ends.

    Returns ``(m + 1,)``: entry 0 is the program start, entry m the end (both zero), entry j
    the junction between moving blocks j-1 and j. Zero-length moves between them are
    transparent; a dwell or stop between them brings the machine to rest.
    """
    m = idx.shape[0]
    out = np.zeros(m + 1)
    if m < 2:
        return out
    seg = idx.astype(np.int32)
    t_out = path.tangents(seg[:-1], length[idx[:-1]])
    t_in = path.tangents(seg[1:], np.zeros(m - 1))
    d = t_in - t_out
    dn = np.linalg.norm(d, axis=1)
    cos_turn = np.clip((t_in * t_out).sum(axis=1), -1.0, 1.0)
    s = np.sqrt(0.5 * (1.0 + cos_turn))  # cos(alpha / 2)
    amax = np.full(3, np.inf)
    for a in machine.axes:
        if a.path_coordinate >= 0:
            amax[a.path_coordinate] = a.max_acceleration
    with np.errstate(divide="ignore", invalid="ignore"):
        # Acceleration along the velocity change t_in - t_out, the axes' limits projected (grbl).
        a_junction = _axis_limit(np.abs(d) / dn[:, None], amax)
        # 1 - s written as (1 - cos alpha) / (2 (1 + s)) with 1 - cos alpha = |d|² / 2: no
        # cancellation for nearly straight junctions.
        one_minus_s = dn * dn / (4.0 * (1.0 + s))
        v2 = a_junction * machine.junction_deviation * s / one_minus_s
    # Straight on (d = 0) or no acceleration limit (velocity steps allowed): not limited.
    v2 = np.where((dn == 0) | np.isinf(a_junction), np.inf, v2)
    v = np.minimum(np.sqrt(v2), np.minimum(cap[:-1], cap[1:]))
    halts = np.cumsum((program.motion == DWELL) | (program.motion == STOP))
    v[halts[idx[1:]] != halts[idx[:-1]]] = 0.0
    out[1:m] = v
    return out


# --------------------------------------------------------------------------------------------
# Look-ahead


def _look_ahead_trapezoid(junction: np.ndarray, L: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Backward then forward pass over constant-acceleration blocks (v_out² <= v_in² + 2 a L).

    Works on squared speeds so the loops need no square roots.
    """
    v2 = (junction * junction).tolist()
    gain = (2.0 * accel * L).tolist()  # inf when the block has no acceleration limit
    m = len(gain)
    w = v2[m]
    for j in range(m - 1, -1, -1):
        w += gain[j]
        if w < v2[j]:
            v2[j] = w
        else:
            w = v2[j]
    w = v2[0]
    for j in range(m):
        w += gain[j]
        if w < v2[j + 1]:
            v2[j + 1] = w
        else:
            w = v2[j + 1]
    return np.sqrt(np.array(v2))


def _look_ahead_scurve(junction, L, accel, jerk) -> np.ndarray:
    """Backward then forward pass with jerk-limited ramps (zero acceleration at block ends)."""
    v = junction.tolist()
    Ls, As, Js = L.tolist(), accel.tolist(), jerk.tolist()
    m = len(Ls)
    w = v[m]
    for j in range(m - 1, -1, -1):
        if v[j] > w:
            w = _reach(w, Ls[j], As[j], Js[j], v[j])
            v[j] = w
        else:
            w = v[j]
    w = v[0]
    for j in range(m):
        if v[j + 1] > w:
            w = _reach(w, Ls[j], As[j], Js[j], v[j + 1])
            v[j + 1] = w
        else:
            w = v[j + 1]
    return np.array(v)


def _reach(v: float, L: float, A: float, J: float, target: float) -> float:
    """Highest speed up to ``target`` reachable from v over distance L by a jerk-limited ramp, mm/s.

    Returns ``target`` early when it is reachable, the common case and cheap to test;
    otherwise solves the ramp's distance equation in closed form (``target > v``).
    """
    dv = target - v
    a_pk = min(A, math.sqrt(dv * J))
    t = dv / a_pk + (a_pk / J if J != math.inf else 0.0)
    if 0.5 * (v + target) * t <= L:
        return target
    if J == math.inf:
        return math.sqrt(v * v + 2.0 * A * L)
    if A != math.inf:
        k = A * A / J
        # Ramp with a constant-acceleration phase: (w² - v²)/(2A) + (v + w) A / (2J) = L.
        c = v * k - v * v - 2.0 * A * L
        w = 0.5 * (-k + math.sqrt(k * k - 4.0 * c))
        if w - v >= k:
            return min(w, target)
    # Pure jerk ramp, x = half its duration: J x³ + 2 v x - L = 0, one positive root.
    if v == 0.0:
        x = (L / J) ** (1.0 / 3.0)
    else:
        p = 2.0 * v / J
        x = 2.0 * math.sqrt(p / 3.0) * math.sinh(math.asinh(1.5 * L / (J * p) * math.sqrt(3.0 / p)) / 3.0)
    return min(v + J * x * x, target)


# --------------------------------------------------------------------------------------------
# Profiles


def _ramp_time(dv, A, J):
    """Duration of a speed change dv >= 0 with zero acceleration at both ends, s (vectorised).

    Peak acceleration ``a = min(A, sqrt(dv J))``; duration ``dv / a + a / J`` (the trapezoid's
    ``dv / A`` when J is inf, zero when A is inf as well: a velocity step).
    """
    dv, A, J = np.broadcast_arrays(np.asarray(dv, float), np.asarray(A, float), np.asarray(J, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        a_pk = np.minimum(A, np.sqrt(dv * J))
        tj = np.divide(a_pk, J, out=np.zeros(dv.shape), where=np.isfinite(J))
        t = dv / a_pk + tj
    return np.where(dv > 0, t, 0.0)


def _ramp_distance(v, w, A, J):
    """Distance of a jerk-limited ramp between speeds v and w, mm: mean speed times duration."""
    return 0.5 * (v + w) * _ramp_time(np.abs(w - v), A, J)


def _block_profiles(L, v0, v1, cap, A, J):
    """Peak speed and the ramp-up, cruise and ramp-down durations of every moving block."""
    if np.isinf(J).all():
        with np.errstate(invalid="ignore"):
            vp = np.minimum(cap, np.sqrt(A * L + 0.5 * (v0 * v0 + v1 * v1)))
    else:
        vp = cap.copy()
        short = _ramp_distance(v0, cap, A, J) + _ramp_distance(v1, cap, A, J) > L
        if short.any():
            # Distance grows with the peak speed: bisect for the peak that just fits.
            lo = np.maximum(v0[short], v1[short])
            hi = cap[short].copy()
            a0, a1, As, Js, Ls = v0[short], v1[short], A[short], J[short], L[short]
            for _ in range(_BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                fits = _ramp_distance(a0, mid, As, Js) + _ramp_distance(a1, mid, As, Js) <= Ls
                lo = np.where(fits, mid, lo)
                hi = np.where(fits, hi, mid)
            vp[short] = lo
    vp = np.maximum(vp, np.maximum(v0, v1))
    t1 = _ramp_time(vp - v0, A, J)
    t2 = _ramp_time(vp - v1, A, J)
    d = 0.5 * (v0 + vp) * t1 + 0.5 * (v1 + vp) * t2
    tc = np.maximum(L - d, 0.0) / vp
    return vp, t1, tc, t2


def _ramp(u, dv, A, J):
    """Speed gained and distance gained over the constant-speed motion, u s into a ramp.

    Valid for ``0 <= u < ramp duration`` (so dv > 0 and the peak acceleration is finite).
    The ramp is a jerk phase (J), a constant-acceleration phase (a_pk) and a mirrored jerk
    phase; with J inf it is the trapezoid's constant acceleration.
    """
    with np.errstate(invalid="ignore"):
        a_pk = np.minimum(A, np.sqrt(dv * J))
    tj = np.divide(a_pk, J, out=np.zeros(u.shape), where=np.isfinite(J))
    total = dv / a_pk + tj
    r = total - u
    gained = np.empty(u.shape)
    area = np.empty(u.shape)
    first = u < tj
    last = ~first & (r < tj)
    middle = ~(first | last)
    # Written with a_pk tj instead of J tj² so that J = inf (tj = 0) stays finite.
    um = u[middle] - tj[middle]
    ap, tjm = a_pk[middle], tj[middle]
    gained[middle] = ap * (0.5 * tjm + um)
    area[middle] = ap * (tjm * tjm / 6.0 + 0.5 * tjm * um + 0.5 * um * um)
    uf, Jf = u[first], J[first]
    gained[first] = 0.5 * Jf * uf * uf
    area[first] = Jf * uf * uf * uf / 6.0
    # The last jerk phase mirrors the first about the ramp's middle.
    rl, Jl, dvl = r[last], J[last], dv[last]
    gained[last] = dvl - 0.5 * Jl * rl * rl
    area[last] = 0.5 * dvl * total[last] - dvl * rl + Jl * rl * rl * rl / 6.0
    return gained, area


def _evaluate_profiles(tau, v0, vp, v1, A, J, t1, tc, t2):
    """Arc length (mm) and speed (mm/s) tau s into each sample's block profile."""
    s = np.empty(tau.shape)
    v = np.empty(tau.shape)
    up = tau < t1
    down = ~up & (tau >= t1 + tc)
    flat = ~(up | down)
    if up.any():
        g, area = _ramp(tau[up], (vp - v0)[up], A[up], J[up])
        s[up] = v0[up] * tau[up] + area
        v[up] = v0[up] + g
    s_up = 0.5 * (v0 + vp) * t1  # distance covered by the whole ramp up
    s[flat] = s_up[flat] + vp[flat] * (tau[flat] - t1[flat])
    v[flat] = vp[flat]
    if down.any():
        u = tau[down] - t1[down] - tc[down]
        base = s_up[down] + vp[down] * tc[down]
        ramping = u < t2[down]
        sd = np.empty(u.shape)
        vd = np.empty(u.shape)
        if ramping.any():
            dsel = np.flatnonzero(down)[ramping]
            g, area = _ramp(u[ramping], (vp - v1)[dsel], A[dsel], J[dsel])
            sd[ramping] = base[ramping] + vp[dsel] * u[ramping] - area
            vd[ramping] = vp[dsel] - g
        over = ~ramping  # rounding put tau at or past the block's end
        dsel = np.flatnonzero(down)[over]
        sd[over] = base[over] + 0.5 * (vp[dsel] + v1[dsel]) * t2[dsel]
        vd[over] = v1[dsel]
        s[down] = sd
        v[down] = vd
    return s, v
