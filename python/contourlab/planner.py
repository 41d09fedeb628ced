"""Feed planning: from a :class:`~contourlab.program.Program` and a machine to the sampled reference.

The planner turns the program into speed profiles along the exact path (DESIGN.md section 6):

* programmed speed: F (mm/s) for G1/G2/G3, ``length / block_time`` for G93 inverse time,
  the machine's rapid rate for G0; F above ``machine.max_feed`` is clamped (one warning);
* per-axis velocity, acceleration (and, for S-curves, jerk) limits projected onto each move's
  direction; arcs use the worst case over the arc (the plane's axes) and a centripetal limit;
* corner speeds by junction deviation (as grbl), capped for short blocks by the centripetal
  limit of the curve they approximate (as Marlin); rest at the program start and end, at
  dwells, at M0/M1 stops and at reversals;
* look-ahead over the whole program: a backward then a forward pass, so that every block's
  entry and exit speeds are reachable within the block;
* trapezoidal profiles, or jerk-limited S-curve profiles when ``machine.profile == "scurve"``.

Profiles belong to *runs* of consecutive blocks that start and end with zero acceleration.
With trapezoids every moving block is its own run (acceleration may jump at a junction). With
S-curves a run spans every junction whose limit the motion never reaches, so acceleration
carries across straight-on and gentle junctions instead of falling to zero at every short
block (which would make a program of short moves crawl).

The continuous motion is sampled at ``t_k = k Ts`` in chunks (:meth:`PlannedPath.samples`):
a sample's run is found by binary search over the run end times, its arc length by the run's
closed-form profile, and the point itself by the C++ path geometry, so every sample lies
exactly on the programmed path.

Everything per block is a compact numpy column (no per-block Python objects), so programs of
millions of blocks plan in seconds and in bounded memory.
"""

from __future__ import annotations

import array
import math
from dataclasses import dataclass, field
from typing import Iterator, Optional

import numpy as np

from . import _core
from .errors import PlanningError
from .geometry import build_path
from .machine import Machine
from .program import ARC_CCW, ARC_CW, AXIS_NAMES, DWELL, LINE, RAPID, STOP, Program

#: Share of the plane axes' acceleration an arc may spend on centripetal acceleration, and the
#: share left for speeding up or slowing down along it. 0.8² + 0.6² = 1, so the in-plane
#: acceleration vector (tangential and centripetal at right angles) never exceeds the axis
#: limit, and neither does any axis component of it, even while an arc's speed changes.
CENTRIPETAL_SHARE = 0.8
TANGENTIAL_SHARE = 0.6

_BISECTION_STEPS = 60  # halves a bracket below 1e-18 of its width: exact in float64
_CHUNK_BLOCKS = 1 << 18  # blocks per vectorised batch in planning: bounds temporaries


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
class _Runs:
    """Profile runs, one column entry per run, and the moving blocks they cover."""

    first: np.ndarray  # (r,) int32 index (among moving blocks) of the run's first block
    count: np.ndarray  # (r,) int32 moving blocks in the run
    v0: np.ndarray  # (r,) entry speed, mm/s
    vp: np.ndarray  # (r,) peak speed, mm/s
    v1: np.ndarray  # (r,) exit speed, mm/s
    accel: np.ndarray  # (r,) path acceleration limit, mm/s²
    jerk: np.ndarray  # (r,) path jerk limit, mm/s³ (a broadcast inf for trapezoids)
    t_up: np.ndarray  # (r,) ramp-up duration, s
    t_cruise: np.ndarray  # (r,) cruise duration, s
    t_down: np.ndarray  # (r,) ramp-down duration, s
    start: np.ndarray  # (r,) start time, s
    block_index: np.ndarray  # (m,) int32 program block index of each moving block
    # S-curve plans only (None with trapezoids, whose runs are single blocks):
    cumulative: Optional[np.ndarray] = None  # (m,) path length before each moving block, mm
    block_offset: Optional[np.ndarray] = None  # (m,) arc length from its run's start, mm
    anchor: Optional[np.ndarray] = None  # (m + 1,) bool: junction ends a run

    @property
    def duration(self) -> np.ndarray:
        return self.t_up + self.t_cruise + self.t_down


@dataclass
class _Units:
    """The timeline: runs and dwells in program order."""

    start: np.ndarray  # (u,) start time, s
    end: np.ndarray  # (u,) end time, s
    run: np.ndarray  # (u,) int32 run index, or -1 for a dwell
    block: np.ndarray  # (u,) int32 program block index of a dwell (-1 for runs)


@dataclass
class PlannedPath:
    """A program's planned feed: speed profiles along the path and the sampler over them.

    Per-block views (``entry_speed`` ... ``block_duration_s``, ``max_speed``, ``accel``,
    ``jerk``, ``run_block``) have one entry per program block and are computed on first use;
    blocks that do not move (dwells, stops, zero-length moves) have zero speeds.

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
    duration_s : float
        End time of the continuous motion, s (``cycle_time_s`` rounds it up to samples).
    length : (n,) float64
        Block length, mm.
    n_runs : int
        Number of profile runs (each starts and ends with zero acceleration).
    """

    program: Program
    machine: Machine
    path: _core.Path
    cycle_time_s: float
    n_steps: int
    warnings: list[str]
    duration_s: float
    length: np.ndarray
    n_runs: int
    _moving: np.ndarray = field(repr=False)  # (m,) int32 program index of each moving block
    _cap: np.ndarray = field(repr=False)  # (m,) speed cap of each moving block, mm/s
    _accel: np.ndarray = field(repr=False)  # (m,) path acceleration limit, mm/s²
    _jerk: Optional[np.ndarray] = field(repr=False)  # (m,) path jerk limit, mm/s³ (S-curve)
    _runs: _Runs = field(repr=False)
    _units: _Units = field(repr=False)
    _cache: dict = field(repr=False, default_factory=dict)

    # ---------------------------------------------------------------- per-block views

    @property
    def max_speed(self) -> np.ndarray:
        """(n,) highest speed each block may run at (feed, rapid rate, axis and centripetal limits), mm/s."""
        return self._scatter("max_speed", self._cap, 0.0)

    @property
    def accel(self) -> np.ndarray:
        """(n,) path acceleration limit of each block, the axes' limits projected, mm/s² (inf: none)."""
        return self._scatter("accel", self._accel, np.inf)

    @property
    def jerk(self) -> np.ndarray:
        """(n,) path jerk limit of each block, mm/s³ (inf with trapezoidal profiles)."""
        return self._scatter("jerk", self._jerk if self._jerk is not None else np.inf, np.inf)

    @property
    def run_block(self) -> np.ndarray:
        """(n,) int64 run each moving block belongs to, -1 for blocks that do not move."""
        if "run_block" not in self._cache:
            out = np.full(len(self.program), -1, dtype=np.int64)
            out[self._moving] = np.repeat(np.arange(self.n_runs), self._runs.count)
            self._cache["run_block"] = out
        return self._cache["run_block"]

    @property
    def entry_speed(self) -> np.ndarray:
        """(n,) planned speed at each block's start, mm/s."""
        return self._block_view()["entry_speed"]

    @property
    def exit_speed(self) -> np.ndarray:
        """(n,) planned speed at each block's end, mm/s."""
        return self._block_view()["exit_speed"]

    @property
    def peak_speed(self) -> np.ndarray:
        """(n,) highest planned speed within each block, mm/s."""
        return self._block_view()["peak_speed"]

    @property
    def block_start_s(self) -> np.ndarray:
        """(n,) time each block starts, s."""
        return self._block_view()["block_start_s"]

    @property
    def block_duration_s(self) -> np.ndarray:
        """(n,) time each block lasts (dwells: the dwell time; stops: zero), s."""
        return self._block_view()["block_duration_s"]

    @property
    def feed_length_mm(self) -> float:
        """Total length of the feed moves (G1, G2, G3), mm."""
        m = self.program.motion
        return float(self.length[(m == LINE) | (m == ARC_CW) | (m == ARC_CCW)].sum())

    @property
    def rapid_length_mm(self) -> float:
        """Total length of the rapid moves (G0), mm."""
        return float(self.length[self.program.motion == RAPID].sum())

    def _scatter(self, name, values, fill):
        if name not in self._cache:
            out = np.full(len(self.program), fill, dtype=np.float64)
            out[self._moving] = values
            self._cache[name] = out
        return self._cache[name]

    def _block_view(self) -> dict:
        """Where and how fast each block starts and ends inside its run (computed once)."""
        if "entry_speed" in self._cache:
            return self._cache
        n = len(self.program)
        runs, units, idx = self._runs, self._units, self._moving
        m, nr = idx.shape[0], self.n_runs
        entry, exit_, peak = np.zeros(n), np.zeros(n), np.zeros(n)
        block_start, duration = np.zeros(n), np.zeros(n)
        if m:
            r = np.repeat(np.arange(nr), runs.count)
            first = runs.first.astype(np.int64)
            last = first + runs.count - 1
            run_duration = runs.duration
            tau0 = np.zeros(m)
            tau1 = np.zeros(m)
            v_in = runs.v0[r]
            v_out = runs.v1[r]
            if runs.anchor is not None:
                interior = np.flatnonzero(~runs.anchor[1:m]) + 1  # junctions inside runs
                if interior.size:
                    rj = r[interior]
                    tj, vj = _time_at_distance(
                        runs.block_offset[interior], runs.v0[rj], runs.vp[rj], runs.v1[rj],
                        runs.accel[rj], runs.jerk[rj], runs.t_up[rj], runs.t_cruise[rj], runs.t_down[rj],
                    )
                    tau0[interior], v_in[interior] = tj, vj
                    tau1[interior - 1], v_out[interior - 1] = tj, vj
            tau1[last] = run_duration
            # A run's speed rises, holds, then falls: a block spanning the end of the ramp up
            # or part of the cruise reaches the run's peak, any other peaks at one of its ends.
            spans_peak = (tau0 <= runs.t_up[r] + runs.t_cruise[r]) & (tau1 >= runs.t_up[r])
            peak[idx] = np.where(spans_peak, runs.vp[r], np.maximum(v_in, v_out))
            entry[idx], exit_[idx] = v_in, v_out
            block_start[idx] = runs.start[r] + tau0
            duration[idx] = tau1 - tau0
        motion = self.program.motion
        du = np.flatnonzero(units.run < 0)
        block_start[units.block[du]] = units.start[du]
        duration[units.block[du]] = units.end[du] - units.start[du]
        # Stops and zero-length moves take no time, at the end of the timed block before them.
        timed = np.zeros(n, dtype=bool)
        timed[idx] = True
        timed |= motion == DWELL
        others = np.flatnonzero(~timed)
        if others.size:
            ends = block_start + duration
            prev = np.maximum.accumulate(np.where(timed, np.arange(n), -1))[others]
            block_start[others] = np.where(prev >= 0, ends[np.maximum(prev, 0)], 0.0)
        self._cache.update(
            entry_speed=entry, exit_speed=exit_, peak_speed=peak,
            block_start_s=block_start, block_duration_s=duration,
        )
        return self._cache

    # ---------------------------------------------------------------- sampling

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

        units, runs = self._units, self._runs
        n_units = units.end.shape[0]
        unit = np.searchsorted(units.end, t, side="right")
        # The last sample is the final position by definition, whatever rounding put t there.
        unit[k >= self.n_steps - 1] = n_units
        segment = np.full(n, nblocks - 1, dtype=np.int32)
        arc = np.zeros(n)
        feed = np.zeros(n)
        arc[unit >= n_units] = self.length[nblocks - 1]
        inside = np.flatnonzero(unit < n_units)
        u = unit[inside]
        run = units.run[u]
        dwelling = run < 0
        segment[inside[dwelling]] = units.block[u[dwelling]]
        moving = inside[~dwelling]
        if moving.size:
            r = run[~dwelling]
            tau = t[moving] - units.start[u[~dwelling]]
            s, v = _evaluate_profiles(
                tau, runs.v0[r], runs.vp[r], runs.v1[r], runs.accel[r], runs.jerk[r],
                runs.t_up[r], runs.t_cruise[r], runs.t_down[r],
            )
            j = runs.first[r].astype(np.int64)  # moving-block index of each sample
            if runs.anchor is not None:
                multi = runs.count[r] > 1
                if multi.any():
                    # Which block of a multi-block run: search the cumulative block lengths.
                    jm = j[multi]
                    key = runs.cumulative[jm] + s[multi]
                    found = np.searchsorted(runs.cumulative, key, side="right") - 1
                    j[multi] = np.clip(found, jm, jm + runs.count[r[multi]] - 1)
                s = s - runs.block_offset[j]
            block = runs.block_index[j]
            # Rounding can push s a hair past either end; the path parameter stays in the block.
            arc[moving] = np.clip(s, 0.0, self.length[block])
            feed[moving] = v
            segment[moving] = block

        points = self.path.points(segment, arc)
        tangents = self.path.tangents(segment, arc)
        standing = np.ones(n, dtype=bool)
        standing[moving] = False
        tangents[standing] = 0.0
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
    program : Program or path
        Parsed program: positions mm, feeds mm/s, inverse times and dwells s; or a G-code file
        (read with :func:`contourlab.parse_file`).
    machine : Machine or str or path
        Axis limits (mm/s, mm/s², mm/s³), rapid rate and maximum feed (mm/s), junction
        deviation (mm), profile kind and control period Ts (s); or a preset name or a machine
        TOML file (:meth:`Machine.load`).

    Returns
    -------
    PlannedPath
        Speed profiles and the sampler.

    Raises
    ------
    PlanningError
        A block moves an axis the machine lacks, or a feed move has no positive feed rate;
        file and line are the block's, column 1.
    TypeError
        ``program`` or ``machine`` is of neither kind.
    """
    from .arguments import check_plan_arguments

    program, machine = check_plan_arguments(program, machine)
    n = len(program)
    path = build_path(program)
    warnings = list(program.warnings) + machine.warnings
    _check_axes(program, machine)
    motion = program.motion
    length = np.asarray(path.lengths, dtype=np.float64)
    is_arc = (motion == ARC_CW) | (motion == ARC_CCW)
    is_feed = (motion == LINE) | is_arc
    is_moving = (motion <= ARC_CCW) & (length > 0)
    programmed = _programmed_speed(program, machine, length, is_feed, is_moving, warnings)

    idx = np.flatnonzero(is_moving).astype(np.int32)
    m = idx.shape[0]
    L = length[idx]
    scurve = machine.profile == "scurve"
    cap, accel, jerk = _block_limits(program, machine, path, idx, length, is_arc, programmed[idx], scurve)
    del programmed
    limit = _junction_limits(program, machine, path, idx, length, cap)
    # The exact look-ahead of constant-acceleration profiles: with trapezoids it is the plan,
    # with S-curves it tells which junction limits the motion actually reaches.
    v_trap = _look_ahead_trapezoid(limit, L, accel)
    scurve = scurve and m > 0 and bool(np.isfinite(jerk).any())

    if scurve:
        anchor = _run_boundaries(limit, v_trap, cap)
        del v_trap
        bounds = np.flatnonzero(anchor)
        first = bounds[:-1]
        count = np.diff(bounds)
        run_len = np.add.reduceat(L, first)
        # Inside a run the profile must respect every block's limits: take the tightest.
        run_cap = np.minimum.reduceat(cap, first)
        run_acc = np.minimum.reduceat(accel, first)
        run_jerk = np.minimum.reduceat(jerk, first)
        v_bound = limit[bounds]
        v_bound[:-1] = np.minimum(v_bound[:-1], run_cap)
        v_bound[1:] = np.minimum(v_bound[1:], run_cap)
        v_bound = _look_ahead_scurve(v_bound, run_len, run_acc, run_jerk)
        cumulative = np.zeros(m)
        np.cumsum(L[:-1], out=cumulative[1:])
        block_offset = cumulative - np.repeat(cumulative[first], count)
        block_offset[first] = 0.0  # exact zero at run starts, whatever the cumulative rounding
    else:
        anchor = cumulative = block_offset = None
        first = np.arange(m)
        count = np.ones(m, dtype=np.int64)
        run_len, run_cap, run_acc, jerk = L, cap, accel, None
        run_jerk = np.broadcast_to(np.inf, (m,))
        v_bound = v_trap
    del limit
    nr = first.shape[0]
    v0, v1 = v_bound[:-1].copy(), v_bound[1:].copy()
    del v_bound
    vp, t_up, t_cruise, t_down = _profiles(run_len, v0, v1, run_cap, run_acc, run_jerk)
    run_duration = t_up + t_cruise + t_down

    # Timeline: runs and dwells in program order (a dwell always separates runs).
    dwell_idx = np.flatnonzero(motion == DWELL).astype(np.int32)
    if dwell_idx.size:
        unit_key = np.concatenate([idx[first], dwell_idx])
        order = np.argsort(unit_key, kind="stable")
        del unit_key
        unit_run = np.concatenate([np.arange(nr, dtype=np.int32), np.full(dwell_idx.size, -1, np.int32)])[order]
        unit_block = np.concatenate([np.full(nr, -1, np.int32), dwell_idx])[order]
        unit_duration = np.concatenate([run_duration, np.maximum(program.dwell[dwell_idx], 0.0)])[order]
    else:
        unit_run = np.arange(nr, dtype=np.int32)
        unit_block = np.full(nr, -1, dtype=np.int32)
        unit_duration = run_duration
    unit_end = np.cumsum(unit_duration)
    del unit_duration, run_duration
    unit_start = np.zeros_like(unit_end)
    unit_start[1:] = unit_end[:-1]
    run_start = np.empty(nr)
    is_run = unit_run >= 0
    run_start[unit_run[is_run]] = unit_start[is_run]
    total = float(unit_end[-1]) if unit_end.size else 0.0

    runs = _Runs(
        first=first.astype(np.int32), count=count.astype(np.int32), v0=v0, vp=vp, v1=v1,
        accel=run_acc, jerk=run_jerk, t_up=t_up, t_cruise=t_cruise, t_down=t_down, start=run_start,
        block_index=idx, cumulative=cumulative, block_offset=block_offset, anchor=anchor,
    )
    units = _Units(start=unit_start, end=unit_end, run=unit_run, block=unit_block)
    # Samples k = 0..K with K Ts >= total: the last sample is at (or just past) the final
    # position; the 1e-9 keeps a total that is a whole number of periods from gaining a sample.
    if n == 0:
        n_steps = 0
    elif total > 0:
        n_steps = int(math.ceil(total / machine.ts - 1e-9)) + 1
    else:
        n_steps = 1
    return PlannedPath(
        program=program, machine=machine, path=path, cycle_time_s=n_steps * machine.ts,
        n_steps=n_steps, warnings=warnings, duration_s=total, length=length, n_runs=nr,
        _moving=idx, _cap=cap, _accel=accel, _jerk=jerk, _runs=runs, _units=units,
    )


def _run_boundaries(limit: np.ndarray, v_trap: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """Junctions where an S-curve run must end (zero acceleration there), as a mask (m + 1,).

    A run ends at the program's ends, where the machine must stop, and where the exact
    trapezoidal look-ahead reaches a junction's own limit (a corner, or a drop of the block
    speed cap). At every other junction the trapezoidal speed stays below the junction's limit;
    a profile inside a run is accelerated no harder than the run's tightest block allows and
    starts and ends no faster than the trapezoid, so it is pointwise no faster than the
    trapezoid (whose speed at a junction is the envelope of every reachable constraint):
    those junctions can be crossed at any acceleration without ever exceeding their limit.
    """
    m = cap.shape[0]
    anchor = np.zeros(m + 1, dtype=bool)
    anchor[0] = anchor[m] = True
    if m > 1:
        lim = limit[1:m]
        # A limit equal to the larger neighbouring cap constrains nothing the caps don't.
        binding = lim < np.maximum(cap[:-1], cap[1:])
        reached = v_trap[1:m] >= lim * (1.0 - 1e-12)
        anchor[1:m] = (lim == 0) | (binding & reached)
    return anchor


# --------------------------------------------------------------------------------------------
# Per-block limits


def _check_axes(program: Program, machine: Machine) -> None:
    """Raise PlanningError at the first block that moves an axis (X, Y, Z) the machine lacks."""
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
            raise PlanningError(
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
        raise PlanningError(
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


def _axis_limits(machine: Machine, name: str) -> np.ndarray:
    """(3,) limit of the axis driving X, Y, Z (inf for no limit or no such axis)."""
    out = np.full(3, np.inf)
    for a in machine.axes:
        if a.path_coordinate >= 0:
            out[a.path_coordinate] = getattr(a, name)
    return out


def _axis_limit(weights: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Path limit ``min_i limit_i / w_i`` over axes, inf where no weighted axis is limited.

    ``weights`` (m, 3) are the axes' shares of the path quantity (|tangent component|),
    ``limits`` (3,) the axis limits (inf for no limit or an absent axis).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        load = (weights / limits).max(axis=1)  # per unit path quantity, the busiest axis
        return 1.0 / load


def _block_limits(program, machine, path, idx, length, is_arc, programmed, scurve):
    """Speed cap (mm/s), path acceleration (mm/s²) and jerk (mm/s³, None unless S-curve) of moving blocks."""
    m = idx.shape[0]
    cap = np.empty(m)
    accel = np.empty(m)
    jerk = np.empty(m) if scurve else None
    for c0 in range(0, m, _CHUNK_BLOCKS):
        sl = slice(c0, min(c0 + _CHUNK_BLOCKS, m))
        cap[sl], accel[sl], j = _block_limits_chunk(
            program, machine, path, idx[sl], length, is_arc, programmed[sl], scurve
        )
        if scurve:
            jerk[sl] = j
    return cap, accel, jerk


def _block_limits_chunk(program, machine, path, idx, length, is_arc, programmed, scurve):
    vmax = _axis_limits(machine, "max_velocity")
    amax = _axis_limits(machine, "max_acceleration")
    jmax = _axis_limits(machine, "max_jerk")
    m = idx.shape[0]
    L = length[idx]
    arc = is_arc[idx]
    # Lines: the tangent is constant, each axis carries |t_i| of the path speed/accel/jerk.
    weights = np.abs(path.tangents(idx, np.zeros(m)))
    accel_weights = weights.copy()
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
        # Smallest radius of the arc (a spiral's start and end radii differ a little).
        rel_s = program.start[a_idx] - program.center[a_idx]
        rel_e = program.end[a_idx] - program.center[a_idx]
        rel_s[rows, normal] = 0.0
        rel_e[rows, normal] = 0.0
        radius = np.minimum(np.linalg.norm(rel_s, axis=1), np.linalg.norm(rel_e, axis=1))
        plane_accel = np.where(in_plane, amax[None, :], np.inf).min(axis=1)
        # v² / r <= share * a: the centripetal acceleration stays in its budget.
        limit = np.sqrt(CENTRIPETAL_SHARE * plane_accel * radius)
        if scurve:
            # Uniform circular motion has jerk v³ / r²: keep it within the same share.
            plane_jerk = np.where(in_plane, jmax[None, :], np.inf).min(axis=1)
            limit = np.minimum(limit, np.cbrt(CENTRIPETAL_SHARE * plane_jerk * radius * radius))
        centripetal[arc] = limit
    cap = np.minimum(np.minimum(programmed, _axis_limit(weights, vmax)), centripetal)
    accel = _axis_limit(accel_weights, amax)
    jerk = _axis_limit(accel_weights, jmax) if scurve else None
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
    amax = _axis_limits(machine, "max_acceleration")
    for c0 in range(0, m - 1, _CHUNK_BLOCKS):
        c1 = min(c0 + _CHUNK_BLOCKS, m - 1)
        a, b = idx[c0:c1], idx[c0 + 1 : c1 + 1]  # the blocks before and after each junction
        out[c0 + 1 : c1 + 1] = _junction_limits_chunk(machine, path, a, b, length, amax)
    out[1:m] = np.minimum(out[1:m], np.minimum(cap[:-1], cap[1:]))
    halts = np.cumsum((program.motion == DWELL) | (program.motion == STOP))
    stop = np.flatnonzero(halts[idx[1:]] != halts[idx[:-1]])
    out[stop + 1] = 0.0
    return out


def _junction_limits_chunk(machine, path, a, b, length, amax):
    t_out = path.tangents(a, length[a])
    t_in = path.tangents(b, np.zeros(b.shape[0]))
    cos_turn = np.clip((t_in * t_out).sum(axis=1), -1.0, 1.0)
    d = t_in - t_out
    del t_in, t_out
    dn = np.linalg.norm(d, axis=1)
    s = np.sqrt(0.5 * (1.0 + cos_turn))  # cos(alpha / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Acceleration along the velocity change t_in - t_out, the axes' limits projected (grbl).
        a_junction = _axis_limit(np.abs(d) / dn[:, None], amax)
        # 1 - s written as (1 - cos alpha) / (2 (1 + s)) with 1 - cos alpha = |d|² / 2: no
        # cancellation for nearly straight junctions.
        one_minus_s = dn * dn / (4.0 * (1.0 + s))
        v2 = a_junction * machine.junction_deviation * s / one_minus_s
        # Short blocks turning by small angles approximate a curve of radius about
        # L / alpha; junction deviation alone would let such a polyline run far above that
        # curve's centripetal limit, so cap it as an arc of that radius is (as Marlin does).
        alpha = 2.0 * np.arcsin(np.minimum(0.5 * dn, 1.0))
        shorter = np.minimum(length[a], length[b])
        v2 = np.minimum(v2, CENTRIPETAL_SHARE * a_junction * shorter / alpha)
    # Straight on (d = 0) or no acceleration limit (velocity steps allowed): not limited.
    v2 = np.where((dn == 0) | np.isinf(a_junction), np.inf, v2)
    return np.sqrt(v2)


# --------------------------------------------------------------------------------------------
# Look-ahead


def _look_ahead_trapezoid(junction: np.ndarray, L: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Backward then forward pass over constant-acceleration blocks (v_out² <= v_in² + 2 a L), mm/s.

    Works on squared speeds so the loops need no square roots, in flat ``array`` buffers
    (8 bytes a block, not a Python float object each).
    """
    v2 = array.array("d", (junction * junction).tobytes())
    gain = array.array("d", (2.0 * accel * L).tobytes())  # inf when a block has no accel limit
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
    del gain
    return np.sqrt(np.frombuffer(v2, dtype=np.float64))


def _look_ahead_scurve(junction, L, accel, jerk) -> np.ndarray:
    """Backward then forward pass over runs with jerk-limited ramps (zero acceleration at run ends)."""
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
    with np.errstate(divide="ignore", invalid="ignore"):
        a_pk = np.minimum(A, np.sqrt(dv * J))
        t = dv / a_pk
        t += a_pk / J  # nan only for inf / inf: a velocity step, no time
    t[~(dv > 0) | np.isnan(t)] = 0.0
    return t


def _ramp_distance(v, w, A, J):
    """Distance of a jerk-limited ramp between speeds v and w, mm: mean speed times duration."""
    return 0.5 * (v + w) * _ramp_time(np.abs(w - v), A, J)


def _profiles(L, v0, v1, cap, A, J):
    """Peak speed (mm/s) and ramp-up, cruise and ramp-down durations (s) of every run.

    Each run goes from v0 to its peak and down to v1 over its length L (mm), no faster than
    cap, with zero acceleration at both ends; v0 and v1 must be reachable from each other.
    """
    if np.isinf(J).all():
        with np.errstate(invalid="ignore"):
            vp = np.minimum(cap, np.sqrt(A * L + 0.5 * (v0 * v0 + v1 * v1)))
    else:
        vp = cap.copy()
        short = _ramp_distance(v0, cap, A, J) + _ramp_distance(v1, cap, A, J) > L
        if short.any():
            # Distance grows with the peak speed: bisect for the peak that just fits, keeping
            # the lower end feasible. The trapezoid's peak bounds it from above (jerk limits
            # only lengthen the ramps); 2^-44 of that bracket is below 1e-13 relative.
            a0, a1, As, Js, Ls = v0[short], v1[short], A[short], J[short], L[short]
            lo = np.maximum(a0, a1)
            with np.errstate(invalid="ignore"):
                hi = np.minimum(cap[short], np.sqrt(As * Ls + 0.5 * (a0 * a0 + a1 * a1)))
            hi = np.maximum(hi, lo)
            for _ in range(44):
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


def _time_at_distance(s, v0, vp, v1, A, J, t1, tc, t2):
    """Time (s) at which each run profile has covered s mm, and the speed (mm/s) there.

    Closed form in the cruise; bisection on the (monotonic) distance inside the ramps.
    """
    s_up = 0.5 * (v0 + vp) * t1
    s_flat_end = s_up + vp * tc
    tau = np.empty(s.shape)
    up = s < s_up
    down = ~up & (s > s_flat_end)
    flat = ~(up | down)
    tau[flat] = t1[flat] + (s[flat] - s_up[flat]) / vp[flat]
    for sel, lo0, hi0 in ((up, 0.0 * t1, t1), (down, t1 + tc, t1 + tc + t2)):
        if not sel.any():
            continue
        lo, hi = lo0[sel], hi0[sel]
        target = s[sel]
        args = [x[sel] for x in (v0, vp, v1, A, J, t1, tc, t2)]
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            reached = _evaluate_profiles(mid, *args)[0] >= target
            hi = np.where(reached, mid, hi)
            lo = np.where(reached, lo, mid)
        tau[sel] = 0.5 * (lo + hi)
    v = _evaluate_profiles(tau, v0, vp, v1, A, J, t1, tc, t2)[1]
    return tau, v
