"""The worker's side of a campaign: one trial run from the scenario's YAML
and a task, its cell's trial Diagram built once a process and kept; a trial
that raises, or runs past its wall-clock limit, is a record like any other.
"""

from __future__ import annotations

import traceback

from activeeye_drake.campaigns.grid import TrialTask, cell_scenario
from activeeye_drake.plugins import load_plugins
from activeeye_drake.scenario import load_scenario
from activeeye_drake.servo.protocol import CRASHED, WALL_TIME_LIMIT, Failure
from activeeye_drake.wall_clock import WallTimeLimit, wall_time_limit

# A record's status: the trial ran (converged or failed by name), or it
# raised (its traceback kept): a crashed trial is run again by the next run.
FINISHED_STATUS, CRASHED_STATUS = "finished", "crashed"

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
