"""The paper's uncalibrated controller (sections 2.2 and 3).

Stages:

    search -> probe -> approach <-> zoom -> [fixate] -> probe -> refine -> final -> done

The head gazes at the target (search), three probing moves give J, the
reference corner approaches a point just above the target while J is refined
by the estimator, the lenses zoom in stages (J rescaled by the measured k),
the head optionally fixates, J is learned afresh near the target (the linear
model holds only there), the servo refines, and one last move removes the
approach offset with visual feedback off. Only image measurements and the
robot's own commanded moves are used.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.gaze import GazeController, GazeState
from activeeye_drake.servo.protocol import (ILL_CONDITIONED, NO_PROGRESS, Action,
                                            ControllerSummary, Done, Fail, JacobianEstimate,
                                            JacobianEstimator, Look, LookAgain, MoveArm,
                                            Situation, Zoom)
from activeeye_drake.servo_math import (condition_number, offset_goal, servo_displacement,
                                        zoom_factor)
from activeeye_drake.values import CopiesContainers


def zoom_plan(initial_mm: float, final_mm: float, step_mm: float) -> list:
    """Focal lengths to zoom through from ``initial_mm`` to ``final_mm``, in
    steps of at most ``step_mm`` (empty when they are equal)."""
    if final_mm < initial_mm:
        raise ValueError(f"final focal length {final_mm} mm is below the initial "
                         f"{initial_mm} mm: the servo zooms in, never out")
    n = int(np.ceil((final_mm - initial_mm) / step_mm - 1e-9))
    return [float(x) for x in np.linspace(initial_mm, final_mm, n + 1)[1:]]


def stalled(errors: list, steps: int) -> bool:
    """No 10 % progress over the last ``steps`` errors against all before them."""
    return len(errors) > steps and min(errors[-steps:]) > 0.9 * min(errors[:-steps])


@dc.dataclass
class UncalibratedState(CopiesContainers):
    zoom_plan_mm: list                   # focal lengths still to zoom to
    stage: str = "search"
    gaze: GazeState = dc.field(default_factory=GazeState)
    probe_u: list = dc.field(default_factory=list)
    probe_moves: list = dc.field(default_factory=list)
    estimate: JacobianEstimate | None = None
    last_u: np.ndarray | None = None     # the look the last learning step was taken at
    last_move_m: np.ndarray | None = None
    errors_px: list = dc.field(default_factory=list)
    reprobes: int = 0
    fixated: bool = False
    # A probe taken near the target (after fixation, or before refining):
    # far from the target the linear model is only qualitative (section 2.2).
    local_probe: bool = False
    size_before_px: float = float("nan")
    iterations: int = 0
    jacobian_condition: float = float("nan")
    final_u: np.ndarray | None = None


class UncalibratedController:
    """The paper's method, with any Jacobian estimator."""

    def __init__(self, config: ServoConfig, estimator: JacobianEstimator,
                 initial_focal_mm: float):
        self.c = config
        self.estimator = estimator
        self.gaze = GazeController(config)
        self._zoom_plan = zoom_plan(initial_focal_mm, config.final_focal_length_mm,
                                    config.zoom_step_mm)
        self._stages = dict(search=self._gaze, fixate=self._gaze, probe=self._probe,
                            approach=self._servo, refine=self._servo, zoom=self._zoomed,
                            final=self._final)

    def initial_state(self) -> UncalibratedState:
        return UncalibratedState(zoom_plan_mm=list(self._zoom_plan))

    def act(self, s: UncalibratedState, look: Look, situation: Situation) -> Action:
        return self._stages[s.stage](s, look)

    def summary(self, s: UncalibratedState) -> ControllerSummary:
        return ControllerSummary(
            iterations=s.iterations, jacobian_condition=s.jacobian_condition,
            final_u=s.final_u, J=None if s.estimate is None else s.estimate.J,
            estimator=self.estimator.name)

    # ---- stages ---------------------------------------------------------
    def _enter(self, s: UncalibratedState, stage: str) -> None:
        s.stage = stage
        if stage in ("search", "fixate"):
            s.gaze = GazeState()
        if stage == "probe":
            s.probe_u, s.probe_moves, s.last_u, s.last_move_m = [], [], None, None

    def _gaze(self, s, look) -> Action:
        action = self.gaze.act(s.gaze, look, s.stage)
        if action is not None:
            return action
        if s.stage == "fixate":
            s.fixated = True
        self._enter(s, "probe")
        return LookAgain("probe")

    def _probe(self, s, look) -> Action:
        if look.u is None:
            return LookAgain(s.stage, unusable=look.u_reason)
        s.probe_u.append(np.asarray(look.u))
        if len(s.probe_u) <= 3:
            move = np.zeros(3)
            move[len(s.probe_u) - 1] = self.c.probe_step_m
            s.probe_moves.append(move)
            return MoveArm("probe", move)
        du = np.column_stack([b - a for a, b in zip(s.probe_u[:-1], s.probe_u[1:])])
        s.estimate = self.estimator.initialise(du, np.column_stack(s.probe_moves))
        if failure := self._check_condition(s):
            return failure
        s.errors_px = []
        self._enter(s, "refine" if s.local_probe else "approach")
        return self._servo(s, look)

    def _zoomed(self, s, look) -> Action:
        if look.u is None or not np.isfinite(look.target_size_px):
            return LookAgain(s.stage, unusable=look.u_reason or "target size not measured")
        k = zoom_factor(s.size_before_px, look.target_size_px)
        s.estimate = self.estimator.rescale(s.estimate, k)
        s.last_u, s.last_move_m, s.errors_px = None, None, []
        self._enter(s, "approach")
        return self._servo(s, look)

    def _final(self, s, look) -> Action:
        # Visual feedback is off: this look only records where the move ended.
        s.final_u = None if look.u is None else np.asarray(look.u)
        return Done()

    # ---- the servo step -------------------------------------------------
    def _check_condition(self, s) -> Fail | None:
        s.jacobian_condition = condition_number(s.estimate.J)
        if not s.jacobian_condition <= self.c.max_condition:
            return Fail(f"{ILL_CONDITIONED} (condition {s.jacobian_condition:.0f})")
        return None

    def _servo(self, s, look) -> Action:
        if look.u is None:
            return LookAgain(s.stage, unusable=look.u_reason)
        u = np.asarray(look.u)
        if s.last_u is not None and s.last_move_m is not None:
            s.estimate = self.estimator.update(s.estimate, s.last_move_m, u - s.last_u)
            if failure := self._check_condition(s):
                return failure
        J = s.estimate.J
        offset = np.array([0.0, 0.0, self.c.approach_offset_m])
        error = u - offset_goal(J, offset)
        size = float(np.abs(error).max())
        s.errors_px.append(size)
        if stalled(s.errors_px, self.c.no_progress_steps):
            if s.reprobes >= self.estimator.reprobes():
                return Fail(NO_PROGRESS)
            s.reprobes += 1  # J has gone stale: learn it afresh
            self._enter(s, "probe")
            return self._probe(s, look)
        if s.stage == "approach" and size < self.c.zoom_trigger_px:
            if s.zoom_plan_mm:
                s.size_before_px = look.target_size_px
                s.stage = "zoom"
                return Zoom("zoom", s.zoom_plan_mm.pop(0))
            s.local_probe = True
            if self.c.fixate and not s.fixated:
                # Fixate, then learn J afresh for the turned head, near the target.
                self._enter(s, "fixate")
                return self._gaze(s, look)
            # Learn J afresh near the target before refining.
            self._enter(s, "probe")
            return self._probe(s, look)
        s.iterations += 1
        if s.stage == "refine" and size < self.c.converged_px:
            # Visual feedback off: one last move, offset removed.
            s.stage = "final"
            return MoveArm("final", servo_displacement(J, u, np.zeros(3), 1.0, 1.0))
        s.last_u = u
        s.last_move_m = servo_displacement(J, u, offset_goal(J, offset), self.c.gain,
                                           self.c.max_step_m)
        return MoveArm(s.stage, s.last_move_m)
