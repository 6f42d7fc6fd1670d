"""A campaign's grid: one TrialTask a trial (a cell of methods, estimators,
heads, focal lengths and swept values, and a seed), each cell's scenario, and
campaign keys as people read them."""

from __future__ import annotations

import copy
import dataclasses as dc

from activeeye_drake.fidelity.levels import check_renderer_available, level_of
from activeeye_drake.rig.arms import checked_arm
from activeeye_drake.scenario import (Scenario, ScenarioError, SweepConfig, set_scenario_number,
                                      validate_scenario)


@dc.dataclass(frozen=True)
class TrialTask:
    """One trial of a campaign: a cell of the grid and a seed."""

    head: str            # "static", "fixating", "turned" or "passive"
    focal_mm: float
    seed: int
    # The control law's name (its method_name(): keys, records, reports) and
    # its index into campaign.methods (-1: servo.controller). A worker takes
    # the law from the scenario it reads: the task carries plain data only,
    # so that a plugin's law class need not be unpickled before the worker
    # has imported its plugin.
    method: str
    law_index: int = -1
    # Index into campaign.estimators (-1: servo.estimator), and its label.
    estimator_index: int = -1
    estimator: str = ""
    # The value of campaign.sweep.parameter this trial runs at (None: no sweep).
    sweep_value: float | None = None
    sweep_parameter: str = ""

    @property
    def key(self) -> tuple:
        """Every campaign key has this one shape."""
        return (self.method, self.estimator, self.head, float(self.focal_mm), int(self.seed),
                None if self.sweep_value is None else float(self.sweep_value))


# The most trials one campaign's grid may hold: its tasks and records are
# held in memory, and at a trial a second it is already eleven days.
MAX_CAMPAIGN_TRIALS = 1_000_000


def campaign_tasks(scenario: Scenario, trials: int | None = None) -> list[TrialTask]:
    """Every trial of the scenario's grid, cell by cell (first ``trials`` per
    cell if given). A grid of more than MAX_CAMPAIGN_TRIALS is a
    ScenarioError, said before any is made."""
    check_grid_size(scenario, trials)
    c = scenario.campaign
    n = c.trials_per_cell if trials is None else trials
    estimators = (list(enumerate(c.estimators)) if c.estimators
                  else [(-1, scenario.servo.estimator)])
    tasks = []
    for law_index, law in enumerate(c.methods):
        count = n if trials is not None else c.trials_per_law.get(type(law).__name__, n)
        # Each estimator for a law that learns J; the head modes the law can
        # run (a law that does not fixate on servo.fixate, or needs an active
        # head, runs with a still head: static, or turned behind its back).
        variants = ([(i, e.label()) for i, e in estimators] if law.learns_jacobian
                    else [(-1, "")])
        heads = [h for h in c.heads if (h != "fixating" or law.fixates)
                 and (h != "passive" or law.fixed_head)] or ["static"]
        values = [float(v) for v in c.sweep.values] if c.sweep.parameter else [None]
        tasks += [TrialTask(head, float(focal), c.first_seed + i, law.method_name(), law_index,
                            index, label, value, c.sweep.parameter if value is not None else "")
                  for value in values for index, label in variants for head in heads
                  for focal in c.focal_lengths_mm for i in range(count)]
    return tasks


def check_grid_size(scenario: Scenario, trials: int | None = None) -> None:
    c = scenario.campaign
    n = c.trials_per_cell if trials is None else trials
    cells = len(c.focal_lengths_mm) * max(len(c.sweep.values), 1) * max(len(c.estimators), 1)
    total = sum((n if trials is not None else c.trials_per_law.get(type(law).__name__, n))
                * cells * max(len(c.heads), 1) for law in c.methods)
    if total > MAX_CAMPAIGN_TRIALS:
        given = f"--trials {trials}" if trials is not None else \
            f"campaign.trials_per_cell = {c.trials_per_cell}"
        raise ScenarioError(f"the campaign's grid holds up to {total} trials ({given} a cell); "
                            f"one campaign runs at most {MAX_CAMPAIGN_TRIALS}: split it by seed "
                            "(campaign.first_seed) into several")


def cell_scenario(scenario: Scenario, task: TrialTask) -> Scenario:
    """The scenario of a task's cell, validated again."""
    cell = copy.deepcopy(scenario)
    servo = cell.servo
    servo.final_focal_length_mm = task.focal_mm
    servo.fixate = task.head == "fixating"
    if task.head == "passive":
        # A fixed head: the lenses set at the cell's focal length from the start.
        servo.active_head = False
        cell.lens.initial_focal_length_mm = task.focal_mm
    if task.head != "turned":
        cell.trial.head_turn.turn_deg = [0.0, 0.0]
    if task.law_index >= 0:
        servo.controller = copy.deepcopy(cell.campaign.methods[task.law_index])
    if task.estimator_index >= 0:
        servo.estimator = cell.campaign.estimators[task.estimator_index]
    if task.sweep_value is not None:
        set_scenario_number(cell, cell.campaign.sweep.parameter, task.sweep_value)
    # The cell's own one-cell grid.
    cell.campaign.methods, cell.campaign.heads = [copy.deepcopy(servo.controller)], [task.head]
    cell.campaign.focal_lengths_mm, cell.campaign.estimators = [task.focal_mm], []
    cell.campaign.sweep, cell.campaign.trials_per_law = SweepConfig(), {}
    validate_scenario(cell)
    return cell


def check_cells(scenario: Scenario, tasks: list[TrialTask]) -> None:
    """Validates the scenario of every cell of the grid (each method,
    estimator, head, focal length and swept value: its level's renderer, its
    arm) before any trial runs;
    the first bad one is a ScenarioError naming the cell and the value."""
    seen = set()
    for task in tasks:
        cell = task.key[:4] + task.key[5:]
        if cell in seen:
            continue
        seen.add(cell)
        try:
            this = cell_scenario(scenario, task)
            check_renderer_available(level_of(this))
            checked_arm(this)
        except ScenarioError as e:
            where = ", ".join(_cell_parts(task.key, task.sweep_parameter or "value"))
            raise ScenarioError(f"the campaign's cell ({where}) cannot be run: {e}") from None


def key_text(key, value_name: str = "value") -> str:
    """A campaign key as a person reads it (its swept value as
    ``value_name = v``, or ``value v``)."""
    return ", ".join([*_cell_parts(key, value_name), f"seed {normal_key(key)[4]}"])


def _cell_parts(key, value_name: str) -> list[str]:
    method, estimator, head, focal, _, value = normal_key(key)
    parts = [f"method {method}"] + ([f"estimator {estimator}"] if estimator else [])
    parts += [f"head {head}", f"{focal:g} mm"]
    if value is not None:
        parts.append(f"value {value:g}" if value_name == "value" else f"{value_name} = {value:g}")
    return parts


def normal_key(key) -> tuple:
    """A campaign key (a record's list, or a task's tuple) as a tuple of
    (method, estimator, head, focal mm, seed, swept value), each of its
    type; ScenarioError for a key of another shape."""
    if len(key) != 6:
        raise ScenarioError(f"campaign key {key} is not (method, estimator, head, focal, seed, "
                            "sweep value): a results file from an older version; run it into "
                            "a new --out")
    method, estimator, head, focal, seed, value = key
    try:
        if isinstance(seed, float) and not seed.is_integer():
            raise ValueError(seed)
        return (method, estimator, head, float(focal), int(seed),
                None if value is None else float(value))
    except (TypeError, ValueError):
        raise ScenarioError(f"campaign key {key} is not (method, estimator, head, focal, seed, "
                            "sweep value): its focal length, seed or swept value is not a "
                            "number") from None
