"""Where a trial's wall time goes: a stopwatch per part, shared by the systems
of one trial Diagram and read out into the trial's record.

The account is instrumentation, not simulation state: it lives beside the
Diagram (one per built trial, reset at the start of each trial), never in a
Context, and nothing the simulation computes depends on it.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

# The parts a trial's record reports; ``physics`` and ``other`` are what is
# left of the simulator's advance and of the trial, once the measured Python
# parts are taken out.
PARTS = ("setup", "physics", "render", "sensor", "tracking", "control", "other")


class TimeAccount:
    """Accumulates wall time (s) and call counts per named part."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.counters: dict[str, float] = {}

    @contextmanager
    def part(self, name: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - start)

    def add(self, name: str, seconds: float) -> None:
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds
        self.calls[name] = self.calls.get(name, 0) + 1

    def count(self, name: str, amount: float = 1.0) -> None:
        """Adds to a plain counter (e.g. render calls, pixels rendered)."""
        self.counters[name] = self.counters.get(name, 0.0) + amount

    def get(self, name: str) -> float:
        return self.seconds.get(name, 0.0)


def trial_breakdown(account: TimeAccount, setup_s: float, advance_s: float,
                    wall_s: float) -> dict[str, float]:
    """The record's ``timing_s``: the parts of one trial's wall time, s.

    ``advance_s`` is the wall time spent inside ``Simulator.AdvanceTo``; the
    Python parts measured inside it (render, sensor, tracking, control) are
    taken out of it and what remains is the physics and the framework (C++).
    ``other`` is what the trial spent outside setup and the advance (scoring,
    the record); the parts add up to ``wall_s``.
    """
    inside = {name: account.get(name) for name in ("render", "sensor", "tracking", "control")}
    physics = max(advance_s - sum(inside.values()), 0.0)
    parts = dict(setup=setup_s, physics=physics, **inside)
    parts["other"] = max(wall_s - sum(parts.values()), 0.0)
    return {name: parts[name] for name in PARTS}
