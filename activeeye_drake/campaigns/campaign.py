"""Campaigns: the grid of seeded trials a scenario describes, run in parallel
(a local process pool, or a Dask cluster), written as each trial finishes and
resumable.

Drake Diagrams cannot be pickled, so workers receive the scenario (as YAML)
and a seed, build their trial Diagram once per cell and re-randomise a fresh
Context for every trial.
"""

from __future__ import annotations

import sys
from pathlib import Path

from activeeye_drake.campaigns.campaign_lock import CampaignLock
from activeeye_drake.campaigns.dask_cluster import (ClusterFailed, connect, quiet_logger,
                                                    run_on_cluster)
from activeeye_drake.campaigns.grid import TrialTask, normal_key, campaign_tasks, check_cells
from activeeye_drake.campaigns.local_pool import (KILL_AFTER_LIMIT_FACTOR, KILL_AFTER_LIMIT_S,
                                                  WorkerLimits, run_in_processes)
from activeeye_drake.campaigns.provenance import (campaign_scenario_yaml, check_same_scenario,
                                                  new_manifest, new_run, read_manifest,
                                                  scenario_hash, source_revision, scenarios_in,
                                                  write_manifest)
from activeeye_drake.campaigns.results import (RESULTS_FILE, append_record, check_results_path,
                                               read_results, read_results_file, record_line,
                                               repair_tail, rewrite_results)
from activeeye_drake.campaigns.worker import CRASHED_STATUS, run_task
from activeeye_drake.durable_files import DiskFull
from activeeye_drake.fidelity.levels import level_of
from activeeye_drake.plugins import Plugin, check_same_plugins
from activeeye_drake.registry import render_engine
from activeeye_drake.scenario import Scenario, ScenarioError
from activeeye_drake.scenario.errors import first_line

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
    client = connect(scheduler) if scheduler is not None and grid else None
    # The client logs every lost connection with its traceback, a screenful;
    # a campaign says what failed in one line (ClusterFailed).
    quiet = quiet_logger("distributed") if client is not None else None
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
                    reason = first_line(record.get("reason", ""), 200)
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
        reason = first_line(records[-1].get("reason", ""), 200)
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
        yield from run_on_cluster(scenario_yaml, tasks, client, plugins)
        return
    trials_per_process = limits.trials_per_process
    if workers <= 1 and trials_per_process is None:
        for task in tasks:
            yield run_task(scenario_yaml, task, plugins)
        return
    yield from run_in_processes(scenario_yaml, tasks, workers, plugins, limits)


