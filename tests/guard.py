"""The one wall-clock number in the suite, and it is no threshold.

Tests that wait for a subprocess or a thread pass ``timeout=HANG_GUARD_S`` so that a *hang*
(a deadlock, a process that ignores its signal) fails the test instead of stalling the suite
forever. It is set far beyond what any healthy run needs on a loaded single core (seconds),
so it can only ever fire on a hang, never on a slow machine. No test asserts how long
anything took.
"""

HANG_GUARD_S = 900.0
