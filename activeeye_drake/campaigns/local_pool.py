"""A campaign's trials in local worker processes: one process pool a worker,
spawned (a clean interpreter each, which builds its own Diagrams), each
process replaced after its share of trials or when a trial holds it past
its limit, and every worker ending with its driver however the driver ends.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque

from activeeye_drake.campaigns.grid import TrialTask
from activeeye_drake.campaigns.worker import crashed_record, limited_record, run_task

# A worker whose trial has run this long past its wall-clock limit (times
# the limit, plus seconds) is killed by the driver and replaced.
KILL_AFTER_LIMIT_FACTOR, KILL_AFTER_LIMIT_S = 1.25, 5.0


@dc.dataclass(frozen=True)
class WorkerLimits:
    """What bounds a local worker process: the trials it runs before it is
    replaced (None: as many as it is given), and the wall-clock time one
    trial may hold it before the driver kills and replaces it (None: no
    limit). A trial stops itself at its ``trial.wall_time_limit_s``; the
    driver's limit, later, is for a trial stuck where that cannot reach (in
    C code)."""

    trials_per_process: int | None = None
    kill_after_s: float | None = None


def run_in_processes(scenario_yaml: str, tasks: list[TrialTask], workers: int,
                     plugins: tuple[str, ...] = (), limits: WorkerLimits = WorkerLimits()):
    """The tasks' records as they finish, run in ``workers`` processes of
    this machine. Each process runs at most ``limits.trials_per_process``
    trials and is then replaced; one whose trial has held it
    ``limits.kill_after_s`` is killed, the trial recorded as stopped at its
    limit, and replaced. Closing the generator stops the workers."""
    trials_per_process = limits.trials_per_process
    # Spawned (not forked) workers: each starts a clean interpreter and builds
    # its own Diagrams, and renders on its share of the cores. Each has a
    # queue of its own (deal_by_seed), and one whose queue is empty takes
    # the last tasks of the longest other.
    context = multiprocessing.get_context("spawn")
    threads = render_threads_per_worker(workers)

    def new_pool() -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=1, mp_context=context,
                                      initializer=_start_worker,
                                      initargs=(threads, os.getpid()))

    workers = max(workers, 1)
    pools = [new_pool() for _ in range(workers)]
    # The trials given to each worker's current process.
    given = [0] * workers
    processes: dict = {}
    retired: list = []
    queues = deal_by_seed(tasks, workers)
    # Each worker's tasks in flight, in the order it runs them, and when
    # the first of them started (the worker's process runs them in turn).
    in_flight: dict = {}
    started: dict = {}

    submitted = iter(range(1 << 62))

    def replace(worker: int) -> None:
        retired.append(pools[worker])
        pools[worker].shutdown(wait=False)
        pools[worker] = new_pool()
        given[worker] = 0

    def held(worker: int) -> int:
        return sum(1 for w, _, _ in in_flight.values() if w == worker)

    def submit(worker: int, task: TrialTask | None = None) -> bool:
        """Gives the worker ``task``, or the next task it should run; False
        where there is none, or the worker's process must first finish the
        trials it holds (it has run its share and is replaced after them)."""
        own = queues[worker]
        if task is None:
            task = own.popleft() if own else max(queues, key=len).pop() if any(queues) else None
        if task is None:
            return False
        if trials_per_process is not None and given[worker] >= trials_per_process:
            if held(worker):
                own.appendleft(task)
                return False
            replace(worker)
        if not held(worker):
            started[worker] = time.monotonic()
        future = pools[worker].submit(run_task, scenario_yaml, task, plugins)
        given[worker] += 1
        in_flight[future] = (worker, task, next(submitted))
        # The pool's process, kept here: how it ended is read from it
        # after the pool has broken.
        processes[worker] = list((getattr(pools[worker], "_processes", None) or {}).values())
        return True

    def top_up(worker: int) -> None:
        # Two tasks in flight a worker: the next is there when one ends.
        while held(worker) < 2 and submit(worker):
            pass

    def take_back(worker: int) -> list[TrialTask]:
        """The worker's tasks in flight, in order, no longer in flight."""
        mine = sorted(((o, t, f) for f, (w, t, o) in in_flight.items() if w == worker),
                      key=lambda x: x[0])
        for _, _, f in mine:
            del in_flight[f]
        return [t for _, t, _ in mine]

    def restart(worker: int, waiting: list[TrialTask]) -> None:
        replace(worker)
        for task in waiting:
            submit(worker, task)

    def next_deadline() -> float | None:
        """Seconds until the first running trial reaches limits.kill_after_s."""
        if limits.kill_after_s is None:
            return None
        busy = {w for w, _, _ in in_flight.values()}
        if not busy:
            return None
        return max(0.0, min(started[w] for w in busy) + limits.kill_after_s - time.monotonic())

    try:
        for worker in range(workers):
            top_up(worker)
        while in_flight:
            finished, _ = cf.wait(in_flight, timeout=next_deadline(),
                                  return_when=cf.FIRST_COMPLETED)
            if not finished:
                # A trial stuck past its limit where its own timer cannot
                # reach: its process is killed, the trial recorded, and the
                # worker's other tasks run on a new one.
                now = time.monotonic()
                for worker in sorted({w for w, _, _ in in_flight.values()}):
                    if now - started[worker] < limits.kill_after_s:
                        continue
                    stuck, *waiting = take_back(worker)
                    for process in processes.get(worker, []):
                        if process.is_alive():
                            process.kill()
                    restart(worker, waiting)
                    top_up(worker)
                    yield limited_record(stuck, limits.kill_after_s, "killed by the campaign")
                continue
            for future in finished:
                if future not in in_flight:
                    continue
                worker = in_flight[future][0]
                try:
                    record = future.result()
                except cf.process.BrokenProcessPool:
                    # The worker process died under a trial (a signal: a C
                    # library's segfault, the kernel's OOM killer): the one
                    # it was running (its first in order) is a crashed
                    # trial, the worker is replaced, and the tasks queued
                    # behind it run on the new one.
                    dead, *waiting = take_back(worker)
                    record = crashed_record(dead, "the worker process died while running "
                                            f"it ({_exit_status(processes.get(worker, []))})")
                    restart(worker, waiting)
                else:
                    del in_flight[future]
                    started[worker] = time.monotonic()
                top_up(worker)
                yield record
    finally:
        pools = pools + retired
        # Python before 3.14 has no public way to stop a pool's running
        # workers: on an early exit (Ctrl-C) they are terminated here.
        processes = [process for pool in pools
                     for process in (getattr(pool, "_processes", None) or {}).values()]
        for pool in pools:
            pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=10)


def _exit_status(processes: list, wait_s: float = 10.0) -> str:
    """How a broken pool's worker ended, in words. The pool's own thread
    reaps the dead process as it breaks: until it has, the exit code may
    still read None here, so it is waited for."""
    deadline = time.monotonic() + wait_s
    codes = []
    while processes:
        codes = [p.exitcode for p in processes if p.exitcode is not None]
        if codes or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    if not codes:
        return "exit status unknown"
    code = codes[0]
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def deal_by_seed(tasks: list[TrialTask], workers: int) -> list[deque]:
    """The tasks in ``workers`` queues, every task of a seed in one (in the
    tasks' order), the seeds dealt in turn: a seed's cells share its drawn
    start, whose IK a worker solves once and keeps."""
    seeds = sorted({task.seed for task in tasks})
    owner = {seed: i % workers for i, seed in enumerate(seeds)}
    queues = [deque() for _ in range(workers)]
    for task in tasks:
        queues[owner[task.seed]].append(task)
    return queues


def render_threads_per_worker(workers: int) -> int:
    """Render threads for each of ``workers`` processes on this machine's
    cores: Mesa's llvmpipe otherwise starts a thread per core in every
    worker, and workers that oversubscribe the cores run slower."""
    return max(1, (os.cpu_count() or 1) // max(workers, 1))


# How often a worker checks that its driver is alive, s.
DRIVER_CHECK_PERIOD_S = 0.5


def _start_worker(threads: int, driver: int) -> None:
    # Ctrl-C reaches every process of the terminal's group: the driver
    # handles it (and stops the workers), so a worker ignores it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Read by Mesa when a process first renders; a user's own setting wins.
    os.environ.setdefault("LP_NUM_THREADS", str(threads))
    exit_with_parent(driver)


# Linux's prctl option: the signal this process gets when its parent dies.
_PR_SET_PDEATHSIG = 1


def exit_with_parent(parent: int, period_s: float = DRIVER_CHECK_PERIOD_S) -> threading.Thread:
    """Ends this process once ``parent`` (the pid of the process that started
    it) is gone: a driver killed outright (SIGKILL) cannot stop its workers,
    and a worker busy with a trial would otherwise run on, orphaned. On
    Linux the kernel sends SIGKILL when the parent dies (prctl's parent-death
    signal); a parent that died before that was asked for (while this
    process was starting) shows in the parent pid, which then is not
    ``parent`` (an orphan is adopted), and this process ends at once. A
    daemon thread watches the parent pid too, where prctl is not had."""
    _ask_parent_death_signal()
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period_s)
        os._exit(1)

    thread = threading.Thread(target=watch, name="exit_with_parent", daemon=True)
    thread.start()
    return thread


def _ask_parent_death_signal() -> bool:
    """Asks the kernel for SIGKILL when this process's parent dies (Linux);
    False where it cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
