"""A run's figures computed here, from its arrays and the program, not by contourlab.metrics.

The definitions are docs/design.md section 7's, written out plainly:

- feed-move samples: the samples whose reference lies on a G1/G2/G3 block, before the
  program's last planned sample (the settling tail after it is no feed move);
- ``contour_error_max_mm``: the largest contour error of every sample;
- ``contour_error_rms_mm``: the root mean square over the feed-move samples;
- ``contour_error_max_steady_mm``: the largest over the second half of the feed-move time, i.e.
  the last ceil(n/2) of the n feed-move samples;
- ``tracking_error_max_mm``: the largest |R - P| (Euclidean over the axes) of every sample;
- ``command_max_v``: the largest |Vc| of any axis at any sample;
- ``end_error_mm``: the distance of the last position from the program's end point over the
  axes that drive X, Y and Z.

The RMS and the steady figure of a run without feed-move samples are not defined here (NaN):
callers compare runs that have feed moves.
"""

from __future__ import annotations

import math

import numpy as np

from contourlab.program import ARC_CCW, ARC_CW, LINE


def feed_mask(planned, run) -> np.ndarray:
    """(n,) bool: the feed-move samples, from the program's motion codes and the planned length."""
    motion = np.asarray(planned.program.motion)[np.asarray(run.segment)]
    on_feed = (motion == LINE) | (motion == ARC_CW) | (motion == ARC_CCW)
    return on_feed & (np.arange(len(run.t)) < planned.n_steps)


def metrics(planned, run) -> dict:
    """The figures above from a run made with ``keep=True``."""
    ce = np.asarray(run.contour_error, dtype=float)
    feed = feed_mask(planned, run)
    index = np.flatnonzero(feed)
    steady = index[len(index) // 2:]
    tracking = np.sqrt(((run.reference - run.position) ** 2).sum(axis=1))
    end = planned.program.end_position
    last = [run.position[-1, i] - end[c] for i, c in enumerate(planned.machine.path_coordinates) if 0 <= c < 3]
    return {
        "contour_error_max_mm": float(max(ce)),
        "contour_error_rms_mm": math.sqrt(sum(float(x) ** 2 for x in ce[feed]) / len(index)) if len(index) else math.nan,
        "contour_error_max_steady_mm": float(max(ce[steady])) if len(steady) else math.nan,
        "tracking_error_max_mm": float(max(tracking)),
        "command_max_v": float(np.abs(run.command).max()),
        "end_error_mm": math.sqrt(sum(x * x for x in last)),
        "steps": len(run.t),
    }
