"""The simulation releases the GIL: other Python threads run, and two simulations run at once.

No timed assertions: what the main thread observes (the simulations' published step counts,
part-way) is the proof, so a loaded machine or a single CPU changes nothing. Nor does a much
faster machine: should a run end before the main thread could look in, the same check runs
again on a run four times as long (a held GIL fails every length).
"""

from __future__ import annotations

import threading

import numpy as np

from contourlab import _core
from contourlab.machine import Machine

TURNS = 800  # a 20 mm circle, 800 turns at 400 mm/s: about 250,000 control steps of rhc
LONGER = (1, 4, 16)  # TURNS times these, tried in turn until a run is long enough to look into


def long_simulation(turns=TURNS):
    """A Simulation of the paper's X-Y table under rhc (foot estimator, N = 20) and the arrays of
    one long run along a multi-turn circle: (sim, reference, tangent, segment, arc, n)."""
    machine = Machine.preset("paper-xy")
    radius, speed = 20.0, 400.0
    start = np.array([radius, 0.0, 0.0])
    path = _core.Path([_core.Segment.arc(start, start, np.zeros(3), 2, False, turns - 1)])
    controller = _core.RhcController(horizon=20, estimator="foot")
    sim = _core.Simulation(machine.to_core(), path, controller, np.zeros(3))
    length = float(path.lengths[0])
    n = int(length / (speed * machine.ts))
    arc = np.minimum(np.arange(n + 21) * speed * machine.ts, length)
    segment = np.zeros(arc.size, dtype=np.int32)
    reference = np.ascontiguousarray(path.points(segment, arc)[:, :2])
    tangent = np.ascontiguousarray(path.tangents(segment, arc)[:, :2])
    return sim, reference, tangent, segment, arc, n


def seen_while_running(sim, reference, tangent, segment, arc, n):
    """Run ``sim`` in a thread; the step counts the main thread read meanwhile."""
    sim.reset(reference[0].copy(), 0, 0.0)
    seen = set()
    thread = threading.Thread(target=lambda: sim.run(reference, tangent, segment, arc, n))
    thread.start()
    while thread.is_alive():
        seen.add(sim.steps_done)
    thread.join()
    assert sim.steps_done == n
    return seen


def test_python_thread_runs_while_a_simulation_runs():
    """While one thread is inside Simulation.run, the main thread runs Python.

    The proof is by what the main thread sees, not by how long anything takes: the simulation
    publishes its step count as it goes, and the main thread, reading it in a loop, sees it
    strictly between the call's first and last step. Were the GIL held for the whole call, the
    main thread could not execute a bytecode until it returned, and would only ever see 0 or n,
    however long the run.
    """
    for factor in LONGER:
        sim, reference, tangent, segment, arc, n = long_simulation(TURNS * factor)
        seen = seen_while_running(sim, reference, tangent, segment, arc, n)
        inside = {s for s in seen if 0 < s < n}
        if len(inside) >= 2:
            break
    assert len(inside) >= 2, sorted(seen)[:10]


def test_two_threads_simulate_at_once():
    """Two threads each inside Simulation.run at the same moment: the main thread sees both
    simulations part-way at once (again by their published step counts, not by timing)."""
    for factor in LONGER:
        sims = [long_simulation(TURNS * factor) for _ in range(2)]
        for s in sims:
            s[0].reset(s[1][0].copy(), 0, 0.0)
        threads = [threading.Thread(target=lambda s=s: s[0].run(*s[1:])) for s in sims]
        both = 0
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            a, b = (s[0].steps_done for s in sims)
            both += 0 < a < sims[0][5] and 0 < b < sims[1][5]
        for t in threads:
            t.join()
        assert [s[0].steps_done for s in sims] == [s[5] for s in sims]
        if both > 0:
            break
    assert both > 0
