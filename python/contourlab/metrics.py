"""Run metrics (docs/design.md section 7.2): contour error, tracking error and command extremes."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import math

import numpy as np


@dataclass
class Metrics:
    """One run's figures, the fields of the metrics JSON.

    All lengths in mm, times in s, commands in V. ``contour_error_max_mm`` is the largest
    contour error of the run (rapids measured against the rapids as programmed, the settling
    after the program included); ``contour_error_rms_mm`` is over the feed-move samples
    (G1-G3) only; ``contour_error_max_steady_mm`` is the largest contour error over the
    feed-move samples in the second half of the total feed-move time: the steady state the
    paper reports (NaN, null in JSON, when the program has no feed move). ``end_error_mm`` is how far from the
    program's end point the tool settled. ``corner_error_max_mm`` is the largest distance from
    a programmed corner (two feed moves meeting at an angle) to the tool's path, at G-code line
    ``corner_line`` (0 without corners): how far the tool rounded a corner off, which the
    contour error, measured from the tool to the path, cannot see; the line is the move that ends
    at that corner. ``spectral_radius`` is the rhc tuning's linear
    closed-loop check on the machine (None for other controllers), and ``unstable`` marks a
    run simulated with ``force`` although the check failed.
    """

    program: str
    controller: str
    estimator: str | None
    machine: str
    steps: int
    ts_s: float
    sim_time_s: float
    wall_time_s: float
    contour_error_max_mm: float
    contour_error_rms_mm: float
    contour_error_max_steady_mm: float
    tracking_error_max_mm: float
    command_max_v: float
    end_error_mm: float = 0.0
    corner_error_max_mm: float = 0.0
    corner_line: int = 0
    spectral_radius: float | None = None
    unstable: bool = False

    def to_dict(self) -> dict:
        """The JSON object of this run."""
        return asdict(self)


def steady_mask(feed_move: np.ndarray) -> np.ndarray:
    """Samples that count for the steady contour error.

    Parameters
    ----------
    feed_move : (n,) bool
        True where the sample belongs to a feed move (G1, G2, G3).

    Returns
    -------
    (n,) bool
        The feed-move samples from the middle of the total feed-move time on.
    """
    feed_move = np.asarray(feed_move, dtype=bool)
    total = int(feed_move.sum())
    if total == 0:
        return feed_move
    order = np.cumsum(feed_move)  # 1-based index of each feed sample within all feed samples
    return feed_move & (order > total // 2)


def contour_statistics(contour_error: np.ndarray, feed_move: np.ndarray) -> tuple[float, float, float]:
    """Max (every sample), RMS (feed-move samples) and steady max of the contour error, mm;
    RMS and steady are NaN (null in JSON, n/a in tables) for a run without feed moves."""
    ce = np.asarray(contour_error, dtype=float)
    feed_move = np.asarray(feed_move, dtype=bool)
    ce_max = float(ce.max()) if ce.size else 0.0
    if not feed_move.any():
        # Nothing is measured over feed moves when there are none: not a zero.
        return ce_max, math.nan, math.nan
    steady = steady_mask(feed_move)
    feed = ce[feed_move]
    return ce_max, float(np.sqrt(np.mean(feed * feed))), float(ce[steady].max())
