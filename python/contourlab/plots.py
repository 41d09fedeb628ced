"""PNG figures of runs (``--plot FILE.png``), drawn with matplotlib's Agg canvas.

:func:`plot_runs` draws, per controller, the programmed path with the actual tool path whose
deviation from the path is magnified (``foot + M (P - foot)``, M stated in the panel title and
legend), and below them the contour error over time of every controller on one axis.

No pyplot and no global backend switch: the figure renders on its own Agg canvas, so plotting
works headless and does not disturb a caller's matplotlib state. The file is written
atomically (temp file and rename).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .output import figure_format, write_atomic
from .recording import controller_color, controller_names, sample_program_path

#: Most actual-path samples drawn per controller (evenly spaced; each is an exact sample).
PLOT_MAX_PATH_POINTS = 40_000
#: Most points of a contour-error curve (longer runs are drawn as the maximum per bin of steps).
PLOT_MAX_SERIES_POINTS = 20_000
#: Share of the drawn path's extent that the magnified error should span.
MAGNIFIED_SHARE = 0.06
#: Percentile of the feed-move contour error that MAGNIFIED_SHARE applies to.
MAGNIFY_PERCENTILE = 95.0
#: Share of the extent the magnified peak error may reach at most.
PEAK_SHARE = 0.25

_AXES = "XYZ"


def nice_magnification(error_mm: float, extent_mm: float, share: float = MAGNIFIED_SHARE) -> float:
    """A 1-2-5 magnification that makes ``error_mm`` about ``share`` of ``extent_mm``.

    Parameters
    ----------
    error_mm : float
        Largest error to show, mm.
    extent_mm : float
        Size of the drawing, mm.
    share : float
        Target fraction of the extent.

    Returns
    -------
    float
        At least 1 (errors are never shrunk); 1 when there is no error or no extent.
    """
    if not (error_mm > 0 and extent_mm > 0 and math.isfinite(error_mm)):
        return 1.0
    raw = share * extent_mm / error_mm
    if raw <= 1.0:
        return 1.0
    e = math.floor(math.log10(raw))
    for m in (5.0, 2.0, 1.0):
        if m * 10**e <= raw:
            return m * 10**e
    return 10.0**e


def _format_magnification(m: float) -> str:
    return f"{m:.0f}" if m >= 1 and m < 1e6 else f"{m:.0e}"


def _plane(points: np.ndarray) -> tuple[int, int]:
    """The two coordinates (of X, Y, Z) in which the path spreads most, in XYZ order."""
    if points.shape[0] == 0:
        return 0, 1
    extent = points.max(axis=0) - points.min(axis=0)
    a, b = sorted(np.argsort(-extent, kind="stable")[:2])
    return int(a), int(b)


def _positions3(run, machine, pad: np.ndarray) -> np.ndarray:
    """(n, 3) X, Y, Z of a run's actual positions; coordinates without an axis padded."""
    coords = list(machine.path_coordinates)
    out = np.empty((run.position.shape[0], 3))
    for c in range(3):
        out[:, c] = run.position[:, coords.index(c)] if c in coords else pad[c]
    return out


def magnified_path(planned, run, magnification: float, max_points: int = PLOT_MAX_PATH_POINTS):
    """Actual positions with their deviation from the programmed path magnified.

    Each drawn sample is ``foot + M (P - foot)``, with ``foot`` the nearest point of the exact
    path (C++ geometry, searched from the sample's planned block). Samples outside feed moves
    (rapids, dwells) are NaN, so lines break there: their errors are not what is compared.

    Parameters
    ----------
    planned : PlannedPath
    run : Run
        With kept arrays (``keep=True``).
    magnification : float
        M.
    max_points : int
        At most this many evenly spaced samples.

    Returns
    -------
    steps : (m,) int64
        Sample indices drawn.
    points : (m, 3) float64
        Magnified X, Y, Z in mm (NaN outside feed moves).
    """
    n = run.t.shape[0]
    stride = max(1, math.ceil(n / max_points))
    steps = np.arange(0, n, stride, dtype=np.int64)
    if n and steps[-1] != n - 1:
        steps = np.append(steps, n - 1)
    program = planned.program
    pad = np.asarray(program.start[0] if len(program) else np.zeros(3), dtype=float)
    p3 = _positions3(run, planned.machine, pad)[steps]
    feed_move = np.asarray(run.feed_move, dtype=bool) if run.feed_move.size == n else np.ones(n, dtype=bool)
    out = np.full((steps.size, 3), np.nan)
    if run.foot_segment is None:
        return steps, out
    # The run's own foot points: the same stretch of path its contour error was measured on.
    feet = planned.path.points(run.foot_segment[steps], run.foot_arc[steps])
    drawn = feed_move[steps]
    out[drawn] = feet[drawn] + magnification * (p3[drawn] - feet[drawn])
    return steps, out


def _strips_with_breaks(points: np.ndarray, offsets: np.ndarray, select: np.ndarray) -> np.ndarray:
    """The selected strips as one array with NaN rows between them (one plot call, not one per
    strip: drilling programs have thousands)."""
    parts = []
    for j in np.flatnonzero(select):
        parts.append(points[offsets[j]:offsets[j + 1]])
        parts.append(np.full((1, points.shape[1]), np.nan))
    return np.concatenate(parts) if parts else np.zeros((0, points.shape[1]))


def _peak_envelope(t: np.ndarray, y: np.ndarray, max_points: int):
    """At most ``max_points`` points: y itself, or the maximum of each of equal bins of steps
    (peaks are what a contour-error plot must not lose; a min/max band of a signal that
    touches zero on every straight line would fill the plot).

    Returns
    -------
    t, y : ndarray
    bin_steps : int
        Samples per bin (1: not binned).
    """
    n = t.shape[0]
    if n <= max_points:
        return t, y, 1
    size = math.ceil(n / max_points)
    bins = math.ceil(n / size)
    pad = bins * size - n  # < size: the last bin is never empty
    yy = np.concatenate([y, np.full(pad, -np.inf)]).reshape(bins, size)
    return t[::size], yy.max(axis=1), size


def plot_runs(path, planned, runs: Sequence, names: Sequence[str] | None = None, *,
              magnification: float | None = None, title: str | None = None, dpi: int = 120) -> dict:
    """Write a figure: programmed and magnified actual paths per run, and contour error over time.

    Parameters
    ----------
    path : str or Path
        The figure file (written atomically): PNG, SVG or PDF by its extension
        (:func:`contourlab.output.figure_format`; ValueError for another).
    planned : PlannedPath
        The program the runs share.
    runs : sequence of Run
        With kept arrays (``keep=True``).
    names : sequence of str, optional
        Panel names (default: :func:`~contourlab.recording.controller_names` of the specs).
    magnification : float, optional
        One magnification for every panel; by default each panel gets its own 1-2-5 value so
        that its feed-move contour error (95th percentile) spans about 6 % of the drawing's
        smaller side, and its peak at most 25 %.
    title : str, optional
        Figure title (default: program and machine).
    dpi : int
        Resolution.

    Returns
    -------
    dict
        ``magnification`` per name, and the ``plane`` drawn (e.g. ``"XY"``).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fmt = figure_format(path)  # PNG, SVG or PDF by the name's extension: refused before drawing
    runs = list(runs)
    if not runs:
        raise ValueError("plot_runs needs at least one run")
    for r in runs:
        if r.position is None:
            raise ValueError("plot_runs needs runs simulated with keep=True")
    names = list(names) if names is not None else controller_names([r.spec for r in runs])
    pts, offsets, rapid = sample_program_path(planned)
    a, b = _plane(pts)
    plane = _AXES[a] + _AXES[b]
    # Magnify against the drawing's smaller side (unless it is degenerate, a line along one
    # axis): errors scaled to the larger side of a long thin part would cover its features.
    sides = np.ptp(pts[:, [a, b]], axis=0) if pts.shape[0] else np.ones(2)
    extent = float(sides.min() if sides.min() > 0.02 * sides.max() else sides.max())

    n = len(runs)
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(4.6 * ncols, 4.2 * nrows + 3.4), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(nrows + 1, ncols, height_ratios=[4.2] * nrows + [3.4])
    program = planned.program
    fig.suptitle(title or f"{program.filename or '<program>'} on {planned.machine.name}")

    mags = {}
    for i, (run, name) in enumerate(zip(runs, names)):
        ax = fig.add_subplot(grid[i // ncols, i % ncols])
        for is_rapid, style in ((True, dict(color="0.7", lw=0.8, ls=":", label="rapid")),
                                (False, dict(color="0.15", lw=1.0, ls="-", label="programmed"))):
            xy = _strips_with_breaks(pts[:, [a, b]], offsets, rapid == is_rapid)
            if xy.shape[0]:
                ax.plot(xy[:, 0], xy[:, 1], zorder=1, **style)
        fm = run.feed_move if run.feed_move.size == run.t.size else None
        ce = run.contour_error
        ce_feed = ce[fm] if fm is not None and np.any(fm) else ce
        err = float(ce_feed.max()) if ce_feed.size else 0.0
        # Scale by the 95th percentile, not the peak (corner and start transients are a few
        # samples several times the running error and would leave the rest flat), but never
        # so far that the peak leaves the drawing.
        typical = float(np.percentile(ce_feed, MAGNIFY_PERCENTILE)) if ce_feed.size else 0.0
        m = float(magnification) if magnification else min(
            nice_magnification(typical, extent), nice_magnification(err, extent, PEAK_SHARE))
        mags[name] = m
        _, mp = magnified_path(planned, run, m)
        ms = _format_magnification(m)
        ax.plot(mp[:, a], mp[:, b], color=np.array(controller_color(name, i)) / 255.0, lw=1.0,
                label=f"actual, error ×{ms}", zorder=2)
        est = getattr(run.spec, "estimator", None)
        shown = f"{name} ({est} estimator)" if est and est not in name else name
        ax.set_title(f"{shown}: contour error ×{ms}  (max {err:.3g} mm)", fontsize=10)
        ax.set_xlabel(f"{_AXES[a]} (mm)")
        ax.set_ylabel(f"{_AXES[b]} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8, loc="best")

    ax = fig.add_subplot(grid[nrows, :])
    peaks = [float(r.contour_error.max()) for r in runs if r.contour_error.size]
    positive = [p for p in peaks if p > 0]
    # Log scale when the runs differ by more than ~30x: otherwise the best one is a flat line.
    log = len(positive) > 1 and max(positive) / min(positive) > 30
    # Four decades below the best run's peak: enough to see it, not the 1e-12 noise.
    floor = min(positive) * 1e-4 if positive else 0.0
    binned = 1
    for i, (run, name) in enumerate(zip(runs, names)):
        t, y, size = _peak_envelope(run.t, run.contour_error, PLOT_MAX_SERIES_POINTS)
        binned = max(binned, size)
        if log:
            # Exact zeros (standing on the path) cannot be drawn on a log axis: clip them to
            # just below the axis floor so the curve drops out of view instead of breaking.
            y = np.maximum(y, floor * 0.5)
        ax.plot(t, y, color=np.array(controller_color(name, i)) / 255.0, lw=0.9, label=name)
    if log:
        ax.set_yscale("log")
        ax.set_ylim(bottom=floor)
    ax.set_xlabel("time (s)")
    ts_ms = planned.machine.ts * 1e3
    ax.set_ylabel("contour error (mm)" if binned == 1 else f"contour error (mm), max per {binned * ts_ms:g} ms")
    ax.set_title("contour error (distance to the exact programmed path)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best", ncols=min(n, 6))

    def write(tmp):
        fig.savefig(tmp, format=fmt, dpi=dpi)

    write_atomic(path, write)
    return {"magnification": mags, "plane": plane}
