"""A progress bar on stderr for long runs: shown only on a terminal and only once a run has
taken about a second, so short runs and pipes stay clean."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """Call with (done, total) steps; prints ``label [#####.....]  42 %  1.2 s`` in place."""

    def __init__(self, label: str, stream=None, delay_s: float = 1.0, enabled: bool | None = None):
        self.label = label
        self.stream = stream or sys.stderr
        self.delay_s = delay_s
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        elapsed = time.perf_counter() - self.t0
        if elapsed < self.delay_s and done < total:
            return
        if elapsed < self.delay_s and not self.shown:
            return
        frac = min(1.0, done / total)
        width = 30
        bar = "#" * int(frac * width) + "." * (width - int(frac * width))
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f} %  {elapsed:6.1f} s")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the bar's line, if one was drawn."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False
