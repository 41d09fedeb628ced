"""Rerun recordings (``.rrd``) of simulated runs (DESIGN.md section 7, "Rerun recording").

One :class:`Recording` holds a whole command: the programmed path once, then every
controller's run under its own entity root. Data is streamed to the file while the
simulation runs (:meth:`Recording.chunk_logger` is a ``simulate(on_chunk=...)`` hook), so a
run that is interrupted or diverges still leaves a readable file with what was simulated.

Layout
------
Timelines ``time`` (duration, exactly ``k * Ts``) and ``step`` (sequence, ``k``).

``/program/path``
    Static LineStrips3D of the exact programmed path, sampled from the C++ geometry: arcs to
    a chord tolerance, lines by their ends, one strip per run of feed moves (light) or rapids
    (grey), at most :data:`PATH_MAX_POINTS` points.
``/program/feed``
    Planned path speed (the feed the planner commands), mm/s, one row per step, logged with
    the first run (it is the same for all).
``/program/info``
    Static markdown: program, machine, steps.
``/<c>/tool_path``
    The actual tool position as LineStrips3D pieces of :data:`TOOL_PIECE_POINTS` samples, each
    logged at its last sample's time; the 3D view shows every piece up to the time cursor, so
    scrubbing draws the path as it was cut. Full control-rate resolution up to
    :data:`TOOL_MAX_POINTS` per controller (longer runs are decimated evenly).
``/<c>/contour_error``
    Distance to the exact programmed path, mm, one row per control step.
``/<c>/tracking_error/<axis>``
    R - P per axis, mm.
``/<c>/command/<axis>``
    Velocity command Vc per axis, V.
``/<c>/feed``
    Actual path speed of the tool ``|v|`` over the linear axes, mm/s (compare ``/program/feed``).
``/<c>/metrics``
    Static markdown table of the run's metrics, logged when the run completes.

``<c>`` is the controller's name (``p``, ``pff``, ``ccc``, ``rhc``); rhc runs are named
``rhc-foot`` / ``rhc-reference`` only when one recording holds both estimators
(:func:`controller_names`). Machines with fewer than three linear axes are drawn in 3D with
the missing coordinates held at the program's constant value.

Every column is sent with ``send_columns`` (one Arrow chunk per entity and simulation chunk,
never a per-step loop), on the simulation's thread: rerun encodes and writes the file on its
own threads. (A worker thread of ours was tried: on the 2-CPU development machine it was no
faster than logging in place, and slower under load. ``bench/bench_recording.py`` measures the
cost.)
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import uuid
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .program import ARC_CCW, ARC_CW, LINE, RAPID
from .run_chunk import RunChunk, run_slice

#: Most points of the static programmed path; finer arcs and lines are thinned to fit.
PATH_MAX_POINTS = 200_000
#: Chord tolerance of the programmed-path arcs, mm (sagitta of one chord).
PATH_TOLERANCE_MM = 1e-3
#: Samples per logged tool-path piece: small enough that scrubbing the time cursor draws the
#: path smoothly (0.1 s at 1 kHz), big enough that a 10-minute run is only ~6000 rows.
TOOL_PIECE_POINTS = 100
#: Most tool-path points per controller; at 1 kHz that is 1000 s at full resolution.
TOOL_MAX_POINTS = 1_000_000

#: Steps per logged chunk when a finished run is recorded afterwards (:meth:`Recording.log_run`).
LOG_RUN_CHUNK_STEPS = 65536

APPLICATION_ID = "contourlab"

_FEED_COLOR = (230, 230, 230)
_RAPID_COLOR = (120, 120, 120)
_PROGRAM_FEED_COLOR = (160, 160, 160)
#: Colours per controller name, as in the plots (ColorBrewer Set1).
CONTROLLER_COLORS = {
    "p": (228, 26, 28),
    "pff": (255, 127, 0),
    "ccc": (152, 78, 163),
    "rhc": (77, 175, 74),
    "rhc-foot": (77, 175, 74),
    "rhc-reference": (55, 126, 184),
}
_EXTRA_COLORS = [(166, 86, 40), (247, 129, 191), (153, 153, 153), (255, 255, 51), (0, 200, 200)]


def controller_color(name: str, index: int = 0) -> tuple[int, int, int]:
    """RGB colour of a controller (by name, or a fallback picked by ``index``)."""
    return CONTROLLER_COLORS.get(name, _EXTRA_COLORS[index % len(_EXTRA_COLORS)])


def _shade(color, i: int, n: int) -> list[int]:
    """Axis ``i`` of ``n``: the controller's colour, lighter for later axes."""
    f = 0.0 if n <= 1 else 0.55 * i / (n - 1)
    return [int(round(c + (255 - c) * f)) for c in color]


def controller_names(specs: Sequence) -> list[str]:
    """Entity names of runs in one recording.

    A run is named by its controller (``p``, ``pff``, ``ccc``, ``rhc``); rhc runs carry their
    estimator (``rhc-foot``, ``rhc-reference``) only when the recording holds rhc runs with
    more than one estimator. Names that would still repeat (the same controller with different
    tunings) get ``-2``, ``-3``, ... so that no two runs share an entity.

    Parameters
    ----------
    specs : sequence of ControllerSpec or str
        The runs, in order; a string is taken as a plain controller name.

    Returns
    -------
    list of str
    """
    names = [s if isinstance(s, str) else s.name for s in specs]
    labels = [s if isinstance(s, str) else s.label for s in specs]
    by_name: dict[str, set] = {}
    for n, lab in zip(names, labels):
        by_name.setdefault(n, set()).add(lab)
    out = [lab if len(by_name[n]) > 1 else n for n, lab in zip(names, labels)]
    seen: dict[str, int] = {}
    unique = []
    for n in out:
        seen[n] = seen.get(n, 0) + 1
        unique.append(n if seen[n] == 1 else f"{n}-{seen[n]}")
    return unique


def sample_program_path(planned, max_points: int = PATH_MAX_POINTS, tolerance_mm: float = PATH_TOLERANCE_MM):
    """Densely sample the exact programmed path for drawing.

    Arcs get enough points that no chord departs from the arc by more than ``tolerance_mm``
    (and at least 32 per turn); lines get their end points. Consecutive blocks of one kind
    (feed moves G1-G3, or rapids G0) form one strip; dwells and stops do not break a strip.
    Programs that would need more than ``max_points`` are thinned: first the arcs get coarser,
    then every strip keeps evenly spaced vertices (and its ends).

    Parameters
    ----------
    planned : contourlab.planner.PlannedPath
        Its ``program`` and exact ``path`` are used.
    max_points : int
        Upper bound on the number of points returned.
    tolerance_mm : float
        Chord tolerance of arcs, mm.

    Returns
    -------
    points : (m, 3) float64
        X, Y, Z in mm.
    offsets : (k + 1,) int64
        Strip ``j`` is ``points[offsets[j]:offsets[j + 1]]``.
    rapid : (k,) bool
        True for strips of rapids.
    """
    program, path = planned.program, planned.path
    motion = np.asarray(program.motion)
    lengths = np.asarray(path.lengths, dtype=float)
    moving = np.isin(motion, (RAPID, LINE, ARC_CW, ARC_CCW)) & (lengths > 0)
    idx = np.flatnonzero(moving)
    if idx.size == 0:
        return np.zeros((0, 3)), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=bool)
    L = lengths[idx]
    kind_rapid = motion[idx] == RAPID
    is_arc = np.isin(motion[idx], (ARC_CW, ARC_CCW))

    # In-plane arc radius from the program's columns (vectorised; no per-block objects).
    rel = program.start[idx] - program.center[idx]
    rel[np.arange(idx.size), program.normal_axis[idx].astype(np.intp)] = 0.0
    radius = np.sqrt((rel * rel).sum(axis=1))

    def arc_counts(tol):
        r = np.maximum(radius[is_arc], 1e-12)
        # Chord angle for sagitta tol: r (1 - cos(d/2)) = tol; at most pi/16 (32 per turn).
        d = 2.0 * np.arccos(np.clip(1.0 - tol / r, -1.0, 1.0))
        d = np.clip(d, 1e-6, math.pi / 16)
        # L >= r * sweep (helices rise), so this is at least the sweep's need.
        return np.maximum(2, np.ceil(L[is_arc] / (r * d))).astype(np.int64)

    counts = np.ones(idx.size, dtype=np.int64)
    if is_arc.any():
        counts[is_arc] = arc_counts(tolerance_mm)
    # A strip starts at the first moving block and wherever the kind changes or the path jumps.
    starts_strip = np.ones(idx.size, dtype=bool)
    if idx.size > 1:
        jump = np.abs(program.start[idx[1:]] - program.end[idx[:-1]]).max(axis=1) > 1e-9
        starts_strip[1:] = (kind_rapid[1:] != kind_rapid[:-1]) | jump
    n_strips = int(starts_strip.sum())
    total = int(counts.sum()) + n_strips
    if total > max_points and is_arc.any():
        # Coarser arcs first: scale their point counts to fit what lines leave over.
        room = max_points - n_strips - int(counts[~is_arc].sum())
        arc_total = int(counts[is_arc].sum())
        factor = max(room, 2 * int(is_arc.sum())) / arc_total
        if factor < 1.0:
            counts[is_arc] = np.maximum(2, np.floor(counts[is_arc] * factor)).astype(np.int64)

    # One sample per (block, j): j = 0 only at a strip's start, then j = 1 .. count.
    per_block = counts + starts_strip
    block_of = np.repeat(np.arange(idx.size), per_block)
    first = np.cumsum(per_block) - per_block
    j = np.arange(block_of.size) - first[block_of] + (~starts_strip)[block_of]
    s = L[block_of] * j / counts[block_of]
    points = path.points(idx[block_of].astype(np.int32), s)
    strip_id = np.cumsum(starts_strip) - 1
    strip_of_point = strip_id[block_of]
    offsets = np.concatenate([[0], np.cumsum(np.bincount(strip_of_point, minlength=n_strips))]).astype(np.int64)
    rapid = kind_rapid[starts_strip]

    if points.shape[0] > max_points:
        # Still too many (millions of short lines): keep every stride-th vertex of each strip
        # and each strip's last vertex, so strips stay connected at their ends.
        stride = int(math.ceil(points.shape[0] / max(max_points - 2 * n_strips, 1)))
        local = np.arange(points.shape[0]) - offsets[strip_of_point]
        last = np.zeros(points.shape[0], dtype=bool)
        last[offsets[1:] - 1] = True
        keep = (local % stride == 0) | last
        points = points[keep]
        offsets = np.concatenate([[0], np.cumsum(np.bincount(strip_of_point[keep], minlength=n_strips))])
    return points, offsets.astype(np.int64), rapid


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C until the block is done, then raise KeyboardInterrupt.

    One chunk is logged as several ``send_columns`` calls; an interrupt between them would
    leave the file's entities with different row counts. Only possible (and only done) on the
    main thread with Python's default SIGINT handler installed; otherwise a no-op.
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    caught = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


class _Stream:
    """Per-controller state of the streamed tool path."""

    def __init__(self, name: str, color):
        self.name = name
        self.color = color
        self.last_point: np.ndarray | None = None  # (3,) float32: joins consecutive pieces
        self.rows = 0  # steps recorded


class Recording:
    """A Rerun recording of one command's runs, streamed to an ``.rrd`` file.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file; written from the start (the viewer can follow it live), complete
        after :meth:`close`.
    planned : contourlab.planner.PlannedPath
        The planned program all runs share (its machine gives Ts and the axes).
    controllers : sequence of ControllerSpec or str
        The runs this recording will hold, in order; they name the entities
        (:func:`controller_names`) and the default blueprint. More can be added with
        :meth:`add_controller`.
    recording_name : str, optional
        Shown in the viewer's recording list (default: the program's file name).

    Examples
    --------
    >>> with Recording("run.rrd", planned, [spec]) as rec:          # doctest: +SKIP
    ...     run = simulate(planned, spec, on_chunk=rec.chunk_logger(spec))
    ...     rec.log_metrics(spec, run.metrics)
    """

    def __init__(self, path, planned, controllers: Sequence = (), *, recording_name: str | None = None):
        import rerun as rr

        self._rr = rr
        self.path = Path(path)
        self.planned = planned
        machine = planned.machine
        self.machine = machine
        self.axis_names = machine.axis_names
        self.ts_ns = int(round(machine.ts * 1e9))  # integer ns so `time` is exactly k Ts
        # Column of each X/Y/Z coordinate in the machine's axis order (None: not an axis).
        coords = list(machine.path_coordinates)
        self._coord_col = [coords.index(c) if c in coords else None for c in range(3)]
        self._linear_cols = [i for i, c in enumerate(coords) if c >= 0]
        program = planned.program
        self._pad = np.asarray(program.start[0] if len(program) else np.zeros(3), dtype=float)
        total = int(planned.n_steps)
        self._tool_stride = max(1, math.ceil(total / TOOL_MAX_POINTS))
        self._total_steps = total

        self._specs: list = []
        self.names: list[str] = []
        self._streams: dict[str, _Stream] = {}
        self._program_feed_owner: str | None = None  # the run whose chunks carry /program/feed
        self._closed = False

        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
        self.rec.save(str(self.path))
        self.rec.send_recording_name(recording_name or Path(str(program.filename or "program")).name)
        self._log_program()
        controllers = list(controllers)
        for spec, name in zip(controllers, controller_names(controllers)):
            self._add(spec, name)
        self._send_blueprint()

    # -- entities -------------------------------------------------------------------------

    def _add(self, spec, name: str) -> str:
        self._specs.append(spec)
        self.names.append(name)
        stream = _Stream(name, controller_color(name, len(self.names) - 1))
        self._streams[name] = stream
        self._log_styles(stream)
        return name

    def add_controller(self, spec) -> str:
        """Declare one more run after construction; returns its entity name.

        The blueprint is sent again so the new run shows in the views.
        """
        self._check_open()
        names = controller_names(self._specs + [spec])
        if names[:-1] == self.names:
            name = names[-1]
        else:
            # The newcomer would rename runs already written (a second rhc estimator after the
            # first was recorded as "rhc"): keep those entities, name the new run by its label.
            label = spec if isinstance(spec, str) else spec.label
            name = controller_names(self.names + [label])[-1]
        self._add(spec, name)
        self._send_blueprint()
        return name

    def name_of(self, spec) -> str:
        """Entity name of a declared run (by identity first, then by equality)."""
        for s, n in zip(self._specs, self.names):
            if s is spec:
                return n
        for s, n in zip(self._specs, self.names):
            if s == spec:
                return n
        if isinstance(spec, str) and spec in self._streams:
            return spec
        raise KeyError(f"run {spec!r} was not declared in this recording")

    def _log_program(self) -> None:
        rr, rec = self._rr, self.rec
        points, offsets, rapid = sample_program_path(self.planned)
        if points.shape[0]:
            pts = points.astype(np.float32)
            strips = [pts[a:b] for a, b in zip(offsets[:-1], offsets[1:])]
            colors = np.where(rapid[:, None], np.array(_RAPID_COLOR), np.array(_FEED_COLOR)).astype(np.uint8)
            rec.log("/program/path", rr.LineStrips3D(strips, colors=colors), static=True, strict=True)
        rec.log("/program/feed", rr.SeriesLines(names="planned feed", colors=[_PROGRAM_FEED_COLOR]),
                static=True, strict=True)
        m = self.machine
        text = (f"**program** `{self.planned.program.filename or '<program>'}`  \n"
                f"**machine** `{m.name}` (axes {m.axis_names}, Ts = {m.ts * 1e3:g} ms)  \n"
                f"**steps** {self._total_steps} ({self._total_steps * m.ts:.3f} s)")
        rec.log("/program/info", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True, strict=True)

    def _log_styles(self, s: _Stream) -> None:
        rr, rec = self._rr, self.rec
        c = s.name
        rec.log(f"/{c}/tool_path", rr.LineStrips3D.from_fields(colors=[s.color]), static=True, strict=True)
        rec.log(f"/{c}/contour_error", rr.SeriesLines(names=f"{c}", colors=[s.color]), static=True, strict=True)
        q = len(self.axis_names)
        for i, a in enumerate(self.axis_names):
            col = [_shade(s.color, i, q)]
            rec.log(f"/{c}/tracking_error/{a}", rr.SeriesLines(names=f"{c} {a}", colors=col), static=True, strict=True)
            rec.log(f"/{c}/command/{a}", rr.SeriesLines(names=f"{c} {a}", colors=col), static=True, strict=True)
        rec.log(f"/{c}/feed", rr.SeriesLines(names=f"{c} actual", colors=[s.color]), static=True, strict=True)

    def blueprint(self):
        """The default layout: the path in 3D beside the time series of every run."""
        import rerun.blueprint as rrb

        names = self.names
        upto_cursor = [
            rrb.VisibleTimeRange(tl, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative())
            for tl in ("time", "step")
        ]
        space = rrb.Spatial3DView(
            name="programmed path and tool paths (mm)", origin="/",
            contents=["+ /program/path"] + [f"+ /{c}/tool_path" for c in names],
            time_ranges=upto_cursor,
        )
        series = rrb.Vertical(
            rrb.TimeSeriesView(name="contour error (mm)", origin="/",
                               contents=[f"+ /{c}/contour_error" for c in names] or ["- /**"]),
            rrb.TimeSeriesView(name="tracking error R - P (mm)", origin="/",
                               contents=[f"+ /{c}/tracking_error/**" for c in names] or ["- /**"]),
            rrb.TimeSeriesView(name="velocity command (V)", origin="/",
                               contents=[f"+ /{c}/command/**" for c in names] or ["- /**"]),
            rrb.TimeSeriesView(name="feed (mm/s)", origin="/",
                               contents=["+ /program/feed"] + [f"+ /{c}/feed" for c in names]),
            row_shares=[2, 1, 1, 1],
        )
        return rrb.Blueprint(rrb.Horizontal(space, series, column_shares=[1, 1]),
                             rrb.TimePanel(timeline="time"), collapse_panels=False)

    def _send_blueprint(self) -> None:
        # make_active: the viewer remembers the last layout per application id; a recording
        # with other controllers must not open in a stale one.
        self.rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)

    # -- data -----------------------------------------------------------------------------

    def chunk_logger(self, spec) -> Callable[[dict], None]:
        """The ``simulate(on_chunk=...)`` hook that streams one run into this recording.

        Parameters
        ----------
        spec : ControllerSpec or str
            A run declared at construction or with :meth:`add_controller` (a run not yet
            declared is added).

        Returns
        -------
        callable(RunChunk)
            Takes simulate's chunks.
        """
        try:
            name = self.name_of(spec)
        except KeyError:
            name = self.add_controller(spec)

        def on_chunk(chunk: RunChunk) -> None:
            self.log_chunk(name, chunk)

        return on_chunk

    def log_chunk(self, name: str, chunk: RunChunk) -> None:
        """Log one simulation chunk of run ``name``.

        Parameters
        ----------
        name : str
            Entity name of a declared run.
        chunk : RunChunk
            Its steps (simulate's ``on_chunk`` argument).
        """
        self._check_open()
        data = {k: chunk.step0 if k == "step0" else np.asarray(getattr(chunk, k), dtype=float)
                for k in ("step0", "position", "reference", "velocity", "command", "contour_error", "feed")}
        with _sigint_deferred():
            self._log_chunk_now(name, data)

    def log_run(self, spec, run) -> None:
        """Log a finished run (made without streaming) and its metrics in one go.

        Parameters
        ----------
        spec : ControllerSpec or str
            The run's declared spec (added if not declared).
        run : contourlab.simulation.Run
            Must have kept arrays (``keep=True``).
        """
        if run.position is None:
            raise ValueError("log_run needs a run simulated with keep=True")
        try:
            name = self.name_of(spec)
        except KeyError:
            name = self.add_controller(spec)
        # In simulation-sized chunks: bounded temporaries, and the file's chunks look alike
        # whether a run was streamed or logged afterwards.
        for a in range(0, run.t.shape[0], LOG_RUN_CHUNK_STEPS):
            self.log_chunk(name, run_slice(run, a, a + LOG_RUN_CHUNK_STEPS))
        self.log_metrics(name, run.metrics)

    def log_metrics(self, spec, metrics) -> None:
        """Log a finished run's metrics as a static markdown table at ``/<c>/metrics``."""
        self._check_open()
        name = spec if isinstance(spec, str) and spec in self._streams else self.name_of(spec)
        d = metrics.to_dict() if hasattr(metrics, "to_dict") else dict(metrics)
        rows = "\n".join(f"| {k} | {v:.6g} |" if isinstance(v, float) else f"| {k} | {v} |" for k, v in d.items())
        doc = self._rr.TextDocument(f"| metric | value |\n|---|---|\n{rows}\n", media_type=self._rr.MediaType.MARKDOWN)
        self.rec.log(f"/{name}/metrics", doc, static=True, strict=True)

    def _positions3(self, position: np.ndarray) -> np.ndarray:
        """(n, 3) X, Y, Z from machine-axis columns; coordinates without an axis padded."""
        n = position.shape[0]
        out = np.empty((n, 3), dtype=np.float32)
        for c in range(3):
            col = self._coord_col[c]
            out[:, c] = position[:, col] if col is not None else self._pad[c]
        return out

    def _log_chunk_now(self, name: str, data: dict) -> None:
        rr, rec = self._rr, self.rec
        s = self._streams[name]
        step0 = data["step0"]
        pos = data["position"]
        n = pos.shape[0]
        if n == 0:
            return
        k = np.arange(step0, step0 + n, dtype=np.int64)
        index = [rr.TimeColumn("time", duration=(k * self.ts_ns).astype("timedelta64[ns]")),
                 rr.TimeColumn("step", sequence=k)]

        def scalars(entity, values):
            rec.send_columns(entity, indexes=index,
                             columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values, dtype=np.float64)),
                             strict=True)

        scalars(f"/{name}/contour_error", data["contour_error"])
        tracking = data["reference"] - pos
        command = data["command"]
        for i, a in enumerate(self.axis_names):
            scalars(f"/{name}/tracking_error/{a}", tracking[:, i])
            scalars(f"/{name}/command/{a}", command[:, i])
        v = data["velocity"][:, self._linear_cols]
        scalars(f"/{name}/feed", np.sqrt((v * v).sum(axis=1)))
        if self._program_feed_owner in (None, name):
            # The planned feed is the same for every run: log it once, with the first run.
            self._program_feed_owner = name
            scalars("/program/feed", data["feed"])

        # Tool path pieces, decimated evenly for very long runs (always keeping the last step).
        stride = self._tool_stride
        if stride > 1:
            sel = (k % stride == 0) | (k == self._total_steps - 1)
            k_t, p_t = k[sel], pos[sel]
        else:
            k_t, p_t = k, pos
        pts = self._positions3(p_t)
        if s.last_point is not None:
            pts = np.vstack([s.last_point[None, :], pts])
            k_t = np.concatenate([[-1], k_t])  # the carried point's step is never used as a label
        P = TOOL_PIECE_POINTS
        full = (pts.shape[0] - 1) // P
        pieces = []
        if full:
            # Equal-length pieces as one (m, P + 1, 3) array: rerun's numpy fast path (a list
            # of arrays costs a Python conversion per piece). Neighbours share an end point.
            pieces.append((pts[np.arange(full)[:, None] * P + np.arange(P + 1)], k_t[np.arange(1, full + 1) * P]))
        if pts.shape[0] - 1 > full * P:
            pieces.append((pts[None, full * P:], k_t[-1:]))
        for strips, ke in pieces:
            rec.send_columns(
                f"/{name}/tool_path",
                indexes=[rr.TimeColumn("time", duration=(ke * self.ts_ns).astype("timedelta64[ns]")),
                         rr.TimeColumn("step", sequence=ke)],
                columns=rr.LineStrips3D.columns(strips=strips),
                strict=True,
            )
        s.last_point = pts[-1].copy()
        s.rows += n

    # -- lifetime -------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed")

    def rows(self, spec) -> int:
        """Steps recorded so far for a run."""
        return self._streams[self.name_of(spec)].rows

    def close(self) -> None:
        """Flush and close the file (idempotent).

        Called on success and on failure alike (``with`` does it): after an interruption the
        file holds every chunk simulated before it, and is complete (footer written).
        """
        if self._closed:
            return
        self._closed = True
        try:
            self.rec.flush()
        finally:
            self.rec.disconnect()

    def __enter__(self) -> "Recording":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
            return
        # Already failing: close, but do not mask the original exception.
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def record_runs(path, planned, specs: Iterable, runs: Iterable) -> None:
    """Write a recording of finished runs (made with ``keep=True``) in one call.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file.
    planned : PlannedPath
        The program the runs share.
    specs : iterable of ControllerSpec
        Each run's spec, in order.
    runs : iterable of Run
    """
    specs = list(specs)
    with Recording(path, planned, specs) as rec:
        for spec, run in zip(specs, runs):
            rec.log_run(spec, run)
