"""A limit on a trial's wall-clock time (``trial.wall_time_limit_s``).

A trial that runs past it (a plugin's step that never returns, say) is
stopped by a real-time interval timer: its signal raises
:class:`WallTimeLimit` in the trial's own thread, wherever the Python code
is, and the trial is recorded as failing by that name. A BaseException, so
that a plugin's ``except Exception`` cannot swallow it. Timers deliver to
the main thread only: elsewhere (a Dask worker's task thread) the limit is
not kept here, and a hang inside C code that never returns to Python is not
reached either; a campaign's driver stops such a worker process itself
(:mod:`activeeye_drake.campaigns.campaign`).
"""

from __future__ import annotations

import contextlib
import signal
import threading


class WallTimeLimit(BaseException):
    """A trial ran past its wall-clock limit, ``limit_s``."""

    def __init__(self, limit_s: float):
        super().__init__(f"the trial ran past trial.wall_time_limit_s = {limit_s:g} s of wall "
                         "time")
        self.limit_s = limit_s


def can_limit_here() -> bool:
    """Whether this thread can keep a wall-clock limit (POSIX main thread)."""
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def wall_time_limit(limit_s: float):
    """Raises WallTimeLimit in the block once it has run ``limit_s`` seconds
    of wall time (where can_limit_here; elsewhere the block runs unlimited).
    The timer and the handler before it are restored on leaving."""
    if not can_limit_here():
        yield
        return

    def expired(signum, frame):
        raise WallTimeLimit(limit_s)

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
