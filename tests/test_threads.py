"""The simulation releases the GIL: other Python threads run, and two simulations run at once.

No timed assertions: the checks compare counts and CPU-time ratios measured in the same
process, with margins wide enough for a loaded machine.
"""

from __future__ import annotations

import os
import sys
import threading
import time

import numpy as np
import pytest

from contourlab import _core
from contourlab.machine import Machine

TURNS = 800  # a 20 mm circle, 800 turns at 400 mm/s: about 250,000 control steps of rhc


def long_simulation():
    """A Simulation of the paper's X-Y table under rhc (foot estimator, N = 20) and the arrays of
    one long run along a multi-turn circle: (sim, reference, tangent, segment, arc, n)."""
    machine = Machine.preset("paper-xy")
    radius, speed = 20.0, 400.0
    start = np.array([radius, 0.0, 0.0])
    path = _core.Path([_core.Segment.arc(start, start, np.zeros(3), 2, False, TURNS - 1)])
    controller = _core.RhcController(horizon=20, estimator="foot")
    sim = _core.Simulation(machine.to_core(), path, controller, np.zeros(3))
    length = float(path.lengths[0])
    n = int(length / (speed * machine.ts))
    arc = np.minimum(np.arange(n + 21) * speed * machine.ts, length)
    segment = np.zeros(arc.size, dtype=np.int32)
    reference = np.ascontiguousarray(path.points(segment, arc)[:, :2])
    tangent = np.ascontiguousarray(path.tangents(segment, arc)[:, :2])
    return sim, reference, tangent, segment, arc, n


def run_once(sim, reference, tangent, segment, arc, n):
    sim.reset(reference[0].copy(), 0, 0.0)
    status = sim.run(reference, tangent, segment, arc, n).status
    assert not status.diverged, status.reason
    return status


def test_python_thread_runs_while_a_simulation_runs():
    """While one thread is inside Simulation.run, the main thread's Python loop keeps going.

    If run() held the GIL the main thread could not execute a single bytecode until it
    returned, except in the one switch interval before the worker gets into run(). The main
    thread's CPU time while the worker is inside run() is compared with the call's duration.
    """
    args = long_simulation()
    inside = threading.Event()
    done = threading.Event()
    duration = []

    def worker():
        inside.set()
        t0 = time.perf_counter()
        run_once(*args)
        duration.append(time.perf_counter() - t0)
        done.set()

    thread = threading.Thread(target=worker)
    thread.start()
    inside.wait()
    counter = 0
    c0 = time.thread_time()
    while not done.is_set():
        counter += 1
    main_cpu = time.thread_time() - c0
    thread.join()
    assert counter > 0
    switch = sys.getswitchinterval()
    assert duration[0] > 10 * switch, "the simulation is too short to tell (a much faster machine)"
    # Held, the GIL would leave the main thread about one switch interval of the call; released,
    # the main thread spins through all of it (on the other CPU, or sharing one).
    assert main_cpu > 0.2 * duration[0], (main_cpu, duration[0], counter)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two CPUs")
def test_two_threads_simulate_at_once():
    """Two threads each running a long simulation use more than one CPU at a time."""
    sims = [long_simulation() for _ in range(2)]
    ratios = []
    for _ in range(3):  # the best of three: another process may hold a CPU for a while
        threads = [threading.Thread(target=run_once, args=s) for s in sims]
        c0, t0 = time.process_time(), time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        ratios.append((time.process_time() - c0) / (time.perf_counter() - t0))
        if ratios[-1] > 1.3:
            break
    assert max(ratios) > 1.3, ratios
