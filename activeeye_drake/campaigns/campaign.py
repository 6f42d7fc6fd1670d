"""Campaigns: the grid of seeded trials a scenario describes, run in parallel
(a local process pool, or a Dask cluster), written as each trial finishes and
resumable.

Drake Diagrams cannot be pickled, so workers receive the scenario (as YAML)
and a seed, build their trial Diagram once per cell and re-randomise a fresh
Context for every trial.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from pathlib import Path

from activeeye_drake.campaigns.campaign_lock import CampaignLock
from activeeye_drake.campaigns.grid import (TrialTask, normal_key, campaign_tasks, cell_scenario,
                                            check_cells)
from activeeye_drake.campaigns.results import (RESULTS_FILE, append_record, check_results_path,
                                               read_results, read_results_file, record_line,
                                               repair_tail, rewrite_results)
from activeeye_drake.durable_files import DiskFull
from activeeye_drake.fidelity.levels import level_of
from activeeye_drake.plugins import Plugin, check_same_plugins, load_plugins
from activeeye_drake.registry import render_engine
from activeeye_drake.campaigns.provenance import (campaign_scenario_yaml, check_same_scenario,
                                                  new_manifest, new_run, read_manifest,
                                                  scenario_hash, source_revision, scenarios_in,
                                                  write_manifest)
from activeeye_drake.scenario import Scenario, ScenarioError, load_scenario
from activeeye_drake.servo.protocol import CRASHED, WALL_TIME_LIMIT, Failure
from activeeye_drake.wall_clock import WallTimeLimit, wall_time_limit

# A record's status: the trial ran (converged or failed by name), or it
# raised (its traceback kept): a crashed trial is run again by the next run.
FINISHED_STATUS, CRASHED_STATUS = "finished", "crashed"
# How long a campaign waits for a Dask scheduler to answer, s.
SCHEDULER_TIMEOUT_S = 5
# A worker whose trial has run this long past its wall-clock limit (times
# the limit, plus seconds) is killed by the driver and replaced.
KILL_AFTER_LIMIT_FACTOR, KILL_AFTER_LIMIT_S = 1.25, 5.0
# A run whose first this many trials all crash stops (its records kept):
# the rest would crash alike.
FIRST_CRASHES_STOP = 8


class CampaignInterrupted(Exception):
    """The user stopped a campaign (Ctrl-C): ``done`` of ``total`` trials are
    in its results file, and the same command resumes it."""

    def __init__(self, done: int, total: int):
        super().__init__(f"interrupted after {done} of {total} trials; "
                         "the same command resumes")
        self.done, self.total = done, total


def say_on_stderr(message: str) -> None:
    """What a command tells its user beside its output: one line on stderr."""
    print(f"activeeye: {message}", file=sys.stderr, flush=True)


# ---- the worker side -----------------------------------------------------
_TRIALS: dict = {}
_SCENARIOS: dict = {}


def run_task(scenario_yaml: str, task: TrialTask, plugins: tuple[str, ...] = ()) -> dict:
    """Runs one campaign trial in this process (building its cell's trial
    Diagram on first use, after importing the campaign's ``plugins``, files
    by path) and returns its record; never raises. A trial that runs past
    its ``trial.wall_time_limit_s`` is stopped and recorded as failing so
    (its cell's Diagram built again for the next)."""
    cell = (scenario_yaml, task.head, task.focal_mm, task.method, task.estimator_index,
            task.sweep_value)
    try:
        from activeeye_drake.trial import build_trial, run_trial
        load_plugins(plugins)
        if cell not in _TRIALS:
            # Read once a worker; cell_scenario copies it.
            if scenario_yaml not in _SCENARIOS:
                _SCENARIOS[scenario_yaml] = load_scenario(scenario_text=scenario_yaml)
            _TRIALS[cell] = build_trial(cell_scenario(_SCENARIOS[scenario_yaml], task))
        trial = _TRIALS[cell]
        with wall_time_limit(trial.scenario.trial.wall_time_limit_s):
            record = run_trial(trial, task.seed)
        record["status"] = FINISHED_STATUS
    except WallTimeLimit as e:
        _TRIALS.pop(cell, None)
        return limited_record(task, e.limit_s)
    except Exception as e:  # a crashed trial is recorded, the campaign goes on
        return crashed_record(task, f"{type(e).__name__}: {e}", traceback.format_exc(limit=5))
    return _keyed(record, task)


def crashed_record(task: TrialTask, why: str, trace: str = "") -> dict:
    """The record of a trial that crashed (a rerun runs it again)."""
    return _keyed(dict(seed=task.seed, focal_mm=task.focal_mm, fixate=task.head == "fixating",
                       converged=False, **Failure(CRASHED, why).record(),
                       status=CRASHED_STATUS, traceback=trace), task)


def limited_record(task: TrialTask, limit_s: float, how: str = "stopped") -> dict:
    """The record of a trial stopped at its wall-clock limit: a failure by
    that name (kept by a rerun, as any failure is)."""
    return _keyed(dict(seed=task.seed, focal_mm=task.focal_mm, fixate=task.head == "fixating",
                       converged=False,
                       **Failure(WALL_TIME_LIMIT, f"{how} after {limit_s:g} s of wall time"
                                 ).record(), status=FINISHED_STATUS), task)


def _keyed(record: dict, task: TrialTask) -> dict:
    record.update(head=task.head, method=task.method, estimator_config=task.estimator or None,
                  sweep_parameter=task.sweep_parameter or None, sweep_value=task.sweep_value,
                  campaign_key=list(task.key))
    return record


# ---- the driver side -----------------------------------------------------
def run_campaign(scenario: Scenario, out_dir: Path, trials: int | None = None,
                 workers: int = 2, scheduler=None, progress: bool = True,
                 command_line: list[str] | None = None, say=None,
                 plugins: list[Plugin] = ()) -> list[dict]:
    """Runs the scenario's campaign grid into ``out_dir/trials.jsonl``,
    skipping trials already there; returns every record of the campaign.

    Before any work: every cell of the grid is validated (check_cells), and
    the directory's lock is taken (campaign_lock: one writer a directory; a
    campaign already writing it is a ScenarioError naming it). Then
    ``out_dir/campaign.json`` (:mod:`activeeye_drake.campaigns.provenance`) is
    written; a directory started with another scenario is refused
    (ScenarioError), and so is a scheduler that does not answer within
    SCHEDULER_TIMEOUT_S. Trials recorded as crashed are run again, their
    records replaced (their tracebacks kept in the manifest's run log).
    Ctrl-C stops the workers and raises CampaignInterrupted; every finished
    trial is kept. ``say`` (default: standard error) hears what the user
    should know, such as a stale lock taken over. ``plugins``, loaded by the
    caller (plugins.load_plugins), are recorded in the manifest, imported by
    every worker, and must be the same, byte for byte, on a rerun."""
    out_dir = Path(out_dir)
    say = say or say_on_stderr
    grid = campaign_tasks(scenario, trials)
    check_cells(scenario, grid)
    if out_dir.exists() and not out_dir.is_dir():
        raise ScenarioError(f"--out {out_dir} is a file, not a directory")
    # Refused before the directory is made or locked: a manifest of another
    # scenario (read again under the lock).
    manifest = read_manifest(out_dir)
    scenario_yaml = campaign_scenario_yaml(scenario)
    if manifest is not None:
        check_same_scenario(out_dir, manifest, scenario_yaml)
    # Nothing is written where the results file cannot be read (a directory
    # in its place), nor when a scheduler does not answer.
    check_results_path(out_dir / RESULTS_FILE)
    client = _connect(scheduler) if scheduler is not None and grid else None
    # The client logs every lost connection with its traceback, a screenful;
    # a campaign says what failed in one line (ClusterFailed).
    quiet = _quiet_logger("distributed") if client is not None else None
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with CampaignLock(out_dir) as lock:
            if lock.took_over is not None:
                say(f"took over {lock.path} from {lock.took_over}: that process is gone")
            return _run_locked(scenario_yaml, grid, out_dir, workers, client,
                               progress, command_line, list(plugins),
                               worker_limits_for(scenario))
    finally:
        if client is not None:
            client.close()
        if quiet is not None:
            quiet()


def _run_locked(scenario_yaml: str, grid: list[TrialTask], out_dir: Path,
                workers: int, client, progress: bool,
                command_line: list[str] | None, plugins: list[Plugin],
                limits: WorkerLimits | None = None) -> list[dict]:
    path = out_dir / RESULTS_FILE
    this_hash = scenario_hash(scenario_yaml)
    manifest = read_manifest(out_dir)
    if manifest is not None:
        check_same_scenario(out_dir, manifest, scenario_yaml)
        check_same_plugins(out_dir, manifest.get("plugins", []), plugins)
    previous = read_results(path)
    if previous and manifest is None:
        raise ScenarioError(f"{path} holds trials but {out_dir} has no campaign.json (made "
                            "by an older version): give a new --out")
    foreign = {h: n for h, n in scenarios_in(previous).items() if h != this_hash}
    if foreign:
        raise ScenarioError(f"{path} holds {sum(foreign.values())} records of other scenarios "
                            f"({', '.join(map(str, foreign))}): give a new --out")
    repair_tail(path)
    # A crashed trial is run again: its record leaves the file (its
    # traceback goes to this run's log) and the new one takes its place.
    crashed = [r for r in previous if r.get("status") == CRASHED_STATUS]
    done = {normal_key(r["campaign_key"]): r for r in previous if r.get("status") != CRASHED_STATUS}
    tasks = [t for t in grid if normal_key(t.key) not in done]
    fresh = manifest is None
    if fresh:
        manifest = new_manifest(scenario_yaml, command_line)
        if plugins:
            manifest["plugins"] = [p.record() for p in plugins]
    if tasks:
        # Every run that adds trials is logged, and its records name the
        # source revision that made them.
        run = new_run(command_line, len(done))
        if crashed:
            run["retried"] = [dict(campaign_key=r["campaign_key"],
                                   reason=r.get("reason"), traceback=r.get("traceback"),
                                   source_revision=r.get("source_revision"))
                              for r in crashed]
        manifest.setdefault("runs", []).append(run)
    if fresh or tasks:
        write_manifest(out_dir, manifest)
    if crashed:
        rewrite_results(path, list(done.values()))
    revision = source_revision()
    records = list(done.values())
    total = len(records) + len(tasks)
    bar = _progress_bar(len(tasks), len(done), progress)
    failures = sum(1 for r in records if not r.get("converged"))
    finished = _execute(scenario_yaml, tasks, workers, client,
                        tuple(p.importable for p in plugins), limits or WorkerLimits())
    crashed_from_start = 0
    written = 0
    try:
        for record in finished:
            record["scenario_hash"] = this_hash
            record["source_revision"] = revision
            try:
                append_record(path, record)
            except DiskFull as full:
                finished.close()
                if bar is not None:
                    bar.close()
                raise _campaign_disk_full(full, record, written, len(tasks), len(records)) \
                    from None
            written += 1
            records.append(record)
            failures += 0 if record.get("converged") else 1
            if bar is not None:
                bar.set_postfix(failures=failures)
                bar.update(1)
            if crashed_from_start >= 0 and record.get("status") == CRASHED_STATUS:
                crashed_from_start += 1
                if crashed_from_start == min(FIRST_CRASHES_STOP, len(tasks)) < len(tasks):
                    finished.close()
                    if bar is not None:
                        bar.close()
                    reason = str(record.get("reason", "")).splitlines()[0][:200]
                    raise ScenarioError(
                        f"the first {crashed_from_start} trials of this run all crashed "
                        f"(the last: {reason}); stopped: their records and tracebacks "
                        f"are in {path}")
            else:
                crashed_from_start = -1     # a trial ran: the campaign goes on
    except ClusterFailed:
        if bar is not None:
            bar.close()
        raise
    except KeyboardInterrupt:
        finished.close()
        if bar is not None:
            bar.close()
        # Counted from the file: Ctrl-C may come between a record's write and
        # its count here, and the file is what the rerun resumes from.
        raise CampaignInterrupted(len(read_results_file(path).records), total) from None
    if bar is not None:
        bar.close()
    if tasks and crashed_from_start == len(tasks):
        # Fewer trials than FIRST_CRASHES_STOP, every one crashed: not a success.
        reason = str(records[-1].get("reason", "")).splitlines()[0][:200]
        raise ScenarioError(f"every one of the {len(tasks)} trials of this run crashed (the "
                            f"last: {reason}); their records and tracebacks are in {path}")
    return records


def _campaign_disk_full(full: DiskFull, record: dict, written: int, tasks: int,
                        kept: int) -> DiskFull:
    """The full disk a campaign met writing ``record``, said with the room
    its unwritten trials need (at this record's size) and what is kept."""
    left = tasks - written
    return DiskFull(full.path, len(record_line(record)) * left, "about" if left > 1 else "",
                    detail=f"{left} trial(s) unwritten; the {kept} record(s) before are kept "
                           "and the same command resumes once there is room")


def _progress_bar(total: int, already: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, desc=f"trials ({already} already done)", unit="trial")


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


def worker_limits_for(scenario: Scenario) -> WorkerLimits:
    limit_s = scenario.trial.wall_time_limit_s
    return WorkerLimits(trials_per_process_for(scenario),
                        limit_s * KILL_AFTER_LIMIT_FACTOR + KILL_AFTER_LIMIT_S)


def trials_per_process_for(scenario: Scenario) -> int | None:
    """How many trials a local worker process runs before it is replaced
    (None: as many as it is given): as its render engine asks, where the
    trackers see rendered images."""
    level = level_of(scenario)
    return render_engine(level.renderer).trials_per_process if level.renders else None


def _execute(scenario_yaml: str, tasks: list[TrialTask], workers: int, client,
             plugins: tuple[str, ...] = (), limits: WorkerLimits = WorkerLimits()):
    """The tasks' records as they finish: on ``client`` (a Dask Client), in
    ``workers`` local processes, or in this one. Each local process runs
    at most ``limits.trials_per_process`` trials and is then replaced (with
    a limit, one worker is a process of its own, not this one), and one
    whose trial has held it ``limits.kill_after_s`` is killed, the trial
    recorded as stopped at its limit. Closing the generator (as
    run_campaign does on Ctrl-C) stops the workers."""
    if not tasks:
        return
    if client is not None:
        yield from _execute_dask(scenario_yaml, tasks, client, plugins)
        return
    trials_per_process = limits.trials_per_process
    if workers <= 1 and trials_per_process is None:
        for task in tasks:
            yield run_task(scenario_yaml, task, plugins)
        return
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
                worker, task, order = in_flight.pop(future)
                try:
                    record = future.result()
                    started[worker] = time.monotonic()
                except cf.process.BrokenProcessPool:
                    # The worker process died under a trial (a signal: a C
                    # library's segfault, the kernel's OOM killer): the one
                    # it was running (its first in order) is a crashed
                    # trial, the worker is replaced, and the tasks queued
                    # behind it run on the new one.
                    mine = sorted([(order, task)] + [(o, t) for f, (w, t, o) in in_flight.items()
                                                     if w == worker], key=lambda x: x[0])
                    take_back(worker)
                    record = crashed_record(mine[0][1], "the worker process died while running "
                                            f"it ({_exit_status(processes.get(worker, []))})")
                    restart(worker, [t for _, t in mine[1:]])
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


def _quiet_logger(name: str):
    """Silences a library's loggers (``name`` and those under it, which
    Dask gives levels of their own) but for critical messages; returns what
    puts them back."""
    names = [name] + [n for n in logging.root.manager.loggerDict if n.startswith(name + ".")]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)

    def restore() -> None:
        for n, level in levels.items():
            logging.getLogger(n).setLevel(level)
    return restore


def _connect(scheduler):
    """A Dask Client of ``scheduler`` (an address, or a cluster object), or
    ScenarioError naming it when it does not answer in SCHEDULER_TIMEOUT_S."""
    try:
        from distributed import Client
    except ImportError:
        raise ScenarioError("--scheduler needs Dask: pip install 'activeeye_drake[cluster]'") \
            from None
    try:
        return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"--scheduler {scheduler}: no Dask scheduler answered in "
                            f"{SCHEDULER_TIMEOUT_S} s ({first})") from None


def _execute_dask(scenario_yaml: str, tasks: list[TrialTask], client,
                  plugins: tuple[str, ...] = ()):
    """The same trials on a Dask distributed cluster (the plugins' files at
    the same paths on its workers). A trial whose workers kept dying under
    it (Dask's KilledWorker) is a crashed trial; a cluster that stops
    answering, or that has had no worker for CLUSTER_PATIENCE_S while
    trials wait, is a ClusterFailed (one line), the finished trials kept."""
    import distributed
    futures = {client.submit(run_task, scenario_yaml, task, plugins, pure=False): task
               for task in tasks}
    pending = set(futures)
    since_healthy = time.monotonic()
    done_count = 0
    try:
        while pending:
            try:
                finished, pending = distributed.wait(pending, timeout=CLUSTER_POLL_S,
                                                     return_when="FIRST_COMPLETED")
            except TimeoutError:
                finished = set()
            except Exception as e:
                raise ClusterFailed(client, done_count, len(tasks), _first_words(e)) from None
            for future in finished:
                task = futures[future]
                try:
                    record = future.result()
                except distributed.KilledWorker as e:
                    record = crashed_record(task, f"every Dask worker that ran it died ({e})")
                except Exception as e:
                    raise ClusterFailed(client, done_count, len(tasks), _first_words(e)) \
                        from None
                done_count += 1
                yield record
            problem = _cluster_problem(client)
            if problem is None or finished:
                since_healthy = time.monotonic()
            elif time.monotonic() - since_healthy > CLUSTER_PATIENCE_S:
                raise ClusterFailed(client, done_count, len(tasks),
                                    f"{problem} for {CLUSTER_PATIENCE_S:g} s")
    finally:
        try:
            client.cancel(list(futures))
        except Exception:
            pass            # a cluster that is gone has nothing left to cancel


# How often a Dask campaign looks at its cluster, and how long it waits for
# one with no worker (or no scheduler) before it gives up, s.
CLUSTER_POLL_S = 1.0
CLUSTER_PATIENCE_S = 60.0


class ClusterFailed(Exception):
    """A Dask campaign's cluster stopped running its trials: ``done`` of
    ``total`` were finished (and are in the results file)."""

    def __init__(self, client, done: int, total: int, why: str):
        where = getattr(client, "scheduler", None)
        address = getattr(where, "address", None) or "the Dask scheduler"
        super().__init__(f"the Dask cluster at {address} stopped running trials ({why}) after "
                         f"{done} of this run's {total}; those are kept, and the same command "
                         "resumes")
        self.done, self.total = done, total


def _cluster_problem(client) -> str | None:
    """What keeps a cluster from running trials (None: nothing seen)."""
    if client.status != "running":
        return f"the client is {client.status}, not connected to its scheduler"
    try:
        workers = client.scheduler_info(n_workers=-1).get("workers", {})
    except Exception as e:
        return f"its scheduler does not answer ({_first_words(e)})"
    return None if workers else "no worker"


def _first_words(error: BaseException) -> str:
    text = str(error).strip()
    return f"{type(error).__name__}: {text.splitlines()[0][:200]}" if text else \
        type(error).__name__
