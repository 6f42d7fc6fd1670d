"""The paper's uncalibrated controller (sections 2.2 and 3).

Stages:

    search -> probe -> approach <-> zoom -> [fixate] -> probe -> refine -> final -> done

and after a wide search (a corner missing once the search has put the target
at its goal: the lenses zoom out to their widest and the search runs again,
gazing at the pair):

    search -> probe -> approach -> [regaze -> zoom -> probe -> approach]... -> refine ...

The head gazes at the target (search), three probing moves give J, the
reference corner approaches a point just above the target while J is refined
by the estimator, the lenses zoom in stages (J rescaled by the measured k),
the head optionally fixates, J is learned afresh near the target (the linear
model holds only there), the servo refines, and one last move removes the
approach offset with visual feedback off. Only image measurements and the
robot's own commanded moves are used.

J is learned by the trial's Jacobian estimator, not here: each learning step
(the probes, a servo step, a zoom's k) is sent with a ``Learn`` action, and
the same look comes back with the new estimate, where the stage goes on
(``UncalibratedState.awaiting`` says from where).
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np

from activeeye_drake.field_checks import integer_at_least, positive
from activeeye_drake.scenario import ControlLaw, ServoConfig, register_control_law
from activeeye_drake.servo.estimators import make_estimator
from activeeye_drake.servo.gaze import GazeController, GazeState, target_out_of_view
from activeeye_drake.servo.recovery import Recovery
from activeeye_drake.servo.wide_search import WideSearch, zoom_plan
from activeeye_drake.servo.protocol import (CAMERAS, FINAL_STAGE, ILL_CONDITIONED, NO_PROGRESS,
                                            PURSUIT_STAGE, HeadFacts,
                                            REFERENCE_OUT_OF_VIEW, Action, ControllerSummary,
                                            Done, Fail, JacobianEstimate, JacobianEstimator,
                                            Learn, LearnFromProbes, LearnFromStep, Look,
                                            LookAgain, MoveArm, RescaleForZoom, Situation,
                                            Zoom, final_look_u)
from activeeye_drake.servo_math import (capped_step, condition_number, offset_goal,
                                        servo_displacement, smoothed_image_rates, stalled,
                                        target_pseudo_image, zoom_factor)
from activeeye_drake.values import CopiesContainers


# The probing steps' axes, in order: up first, so that a probe near the
# target (the reference corner just above the target's) takes the corners
# apart before it steps towards the head, where the nearer disk would slide
# across the other's corner in one view.
PROBE_AXES = (2, 0, 1)
# The weight of the newest measurement in the target's smoothed image rate.
TARGET_RATE_SMOOTHING = 0.5


def _target_terms(look: Look) -> np.ndarray | None:
    """The target's own pseudo-image terms in this look (None where missing)."""
    return target_pseudo_image(look.target_uv.get("left_camera"),
                               look.target_uv.get("right_camera"))


@dc.dataclass
class UncalibratedState(CopiesContainers):
    zoom_plan_mm: list                   # focal lengths still to zoom to
    stage: str = "search"
    gaze: GazeState = dc.field(default_factory=GazeState)
    probe_u: list = dc.field(default_factory=list)
    probe_moves: list = dc.field(default_factory=list)
    estimate: JacobianEstimate | None = None   # the estimator's latest answer
    # Where the stage goes on once the estimator has answered a Learn ('' when
    # no answer is awaited): "probed", "stepped" or "rescaled".
    awaiting: str = ""
    last_u: np.ndarray | None = None     # the look the last learning step was taken at
    last_move_m: np.ndarray | None = None
    errors_px: list = dc.field(default_factory=list)
    reprobes: int = 0
    fixated: bool = False
    # A probe taken near the target (after fixation, or before refining):
    # far from the target the linear model is only qualitative (section 2.2).
    local_probe: bool = False
    size_before_px: float = float("nan")
    # The trial went wide: the lenses zoomed out to their widest in the search.
    wide: bool = False
    focal_mm: float = float("nan")      # the lenses' command, once the search went wide
    gaze_on_pair: bool = False           # the search gazes at the pair, not the target
    widen_from: tuple | None = None      # (gaze Jacobians, target size px) before going wide
    reference_missed: int = 0            # looks in a row without the reference, searching
    iterations: int = 0
    jacobian_condition: float = float("nan")
    final_u: np.ndarray | None = None
    recoveries: list = dc.field(default_factory=list)   # why the servo searched again
    # The executor's time at the look being decided, and how long the task
    # holds the target once acquired (Situation.pursuit_s), s.
    now_s: float = 0.0
    pursuit_s: float = 0.0
    # When the pursuit began (nan: it has not): the refine stage converged.
    pursuit_started_s: float = float("nan")
    # The target's own pseudo-image terms (servo_math.target_pseudo_image)
    # and the capture time at the look the last servo step was taken from,
    # and at each probe look: what the target's image motion is measured by.
    last_target_w: np.ndarray | None = None
    last_look_s: float = float("nan")
    probe_w: list = dc.field(default_factory=list)
    probe_s: list = dc.field(default_factory=list)
    # The time from one servo look to the next, s (the loop's period, which
    # a predicted target change is carried over).
    cycle_s: float = float("nan")
    # Each camera's target corner at the last servo look, and how fast it
    # moves in the image, px/s (smoothed as the estimator smooths its rate):
    # what look validation is told to expect, once the estimator predicts.
    last_target_uv: dict = dc.field(default_factory=dict)
    target_uv_rate: dict = dc.field(default_factory=dict)
    # Continuous servoing (Situation.continuous): where the flange was at
    # the look the last servo step was taken from, m (J is learned from the
    # arm's measured move between looks, the commanded one being unfinished).
    continuous: bool = False
    flange_at_look_m: np.ndarray | None = None
    last_flange_at_look_m: np.ndarray | None = None


class UncalibratedController(WideSearch, Recovery):
    """The paper's method, with any Jacobian estimator: its probe, servo and
    zoom stages here; its wide search (``servo.wide_search``) and its recovery
    (``servo.recovery``) in their own modules."""

    def __init__(self, config: ServoConfig, estimator: JacobianEstimator,
                 initial_focal_mm: float, widest_focal_mm: float | None = None,
                 image_size_px: tuple[int, int] = (640, 480),
                 law: "Uncalibrated | None" = None):
        """``estimator``: the one the trial's estimator block runs (how often
        J may be learned afresh is read here, nothing is learned with it); ``widest_focal_mm``: the lens's shortest focal
        length (from its specification), where the wide search looks;
        ``image_size_px``: the images' width and height; ``law``: the law's
        own knobs (default: its defaults)."""
        self.c = config
        self.law = law if law is not None else Uncalibrated()
        self.estimator = estimator
        self.gaze = GazeController(config)
        self._zoom_plan = zoom_plan(initial_focal_mm, config.final_focal_length_mm,
                                    self.law.zoom_step_mm)
        self._widest_mm = min(initial_focal_mm, widest_focal_mm or initial_focal_mm)
        self._can_widen = (self.law.wide_search and config.active_head
                           and self._widest_mm < initial_focal_mm)
        self._half_height_px = 0.5 * image_size_px[1]
        # The point the reference corner approaches, above the target's, m.
        self._offset_m = np.array([0.0, 0.0, config.approach_offset_m])
        self._stages = dict(search=self._search, fixate=self._gaze, probe=self._probe,
                            approach=self._servo, refine=self._servo, zoom=self._zoomed,
                            **{PURSUIT_STAGE: self._servo},
                            regaze=self._regaze, final=self._final)
        self._after_learning = dict(probed=self._probed, stepped=self._stepped,
                                    rescaled=self._rescaled)

    def initial_state(self) -> UncalibratedState:
        return UncalibratedState(zoom_plan_mm=list(self._zoom_plan))

    def act(self, s: UncalibratedState, look: Look, situation: Situation) -> Action:
        s.now_s, s.pursuit_s = situation.time_s, situation.pursuit_s
        s.continuous, s.flange_at_look_m = situation.continuous, situation.flange_at_look_m
        if s.awaiting:
            # The estimator has answered: go on where the look was held.
            then, s.awaiting = s.awaiting, ""
            s.estimate = situation.estimate
            return self._after_learning[then](s, look)
        if (self.c.active_head and s.stage in self.RECOVERABLE
                and len(s.recoveries) < self.law.max_recoveries):
            if situation.model_refuted:
                return self._relearn(s, look)
            why = situation.disturbed or self._target_lost(look)
            if why:
                return self._recover(s, look, why)
        return self._stages[s.stage](s, look)

    def prediction(self, s: UncalibratedState) -> tuple | None:
        """What the model says the next look's pseudo-image is: ``(u before
        the last servo step, the change J predicts for it)``, None when the
        last action was not a servo step with a model (a probe, a zoom, a
        turn of the head, the final move)."""
        if (s.stage not in ("approach", "refine") or s.estimate is None
                or s.last_u is None or s.last_move_m is None or s.continuous):
            # (Continuous: the arm is still on its way at the next look.)
            return None
        change = -s.estimate.J @ np.asarray(s.last_move_m, float)
        target = self._predicted_change(s)
        # With the target's own motion over the loop's period, where predicted.
        return s.last_u, change if target is None else change + target

    def target_motion(self, s: UncalibratedState) -> dict | None:
        """How the target moves in each camera, px/s, as the servo's looks
        have measured it: told to look validation once the estimator
        predicts the target's motion (None before, and for a law that
        assumes a still target)."""
        if s.estimate is None or s.estimate.du_dt is None or not s.target_uv_rate:
            return None
        return dict(s.target_uv_rate)

    def summary(self, s: UncalibratedState) -> ControllerSummary:
        return ControllerSummary(
            iterations=s.iterations, jacobian_condition=s.jacobian_condition,
            final_u=s.final_u, J=None if s.estimate is None else s.estimate.J,
            estimator=type(self.c.estimator).__name__, wide_search=s.wide, recoveries=tuple(s.recoveries))

    # ---- stages ---------------------------------------------------------
    def _enter(self, s: UncalibratedState, stage: str) -> None:
        s.stage = stage
        if stage in ("search", "fixate", "regaze"):
            s.gaze = GazeState()
            s.target_uv_rate = {}     # the head turns: the image rates change
        if stage == "probe":
            s.probe_u, s.probe_moves, s.last_u, s.last_move_m = [], [], None, None
            s.probe_w, s.probe_s = [], []

    def _search(self, s, look) -> Action:
        """The search: the target to its goal; after a wide search, the pair
        once both corners are seen. A corner still missing once there sends
        the search wide, once; at the widest, a missing target fails as
        target_out_of_view and a missing reference as reference_out_of_view."""
        wide_now = self._can_widen and not s.wide
        target_missing = any(look.target_uv[c] is None for c in CAMERAS)
        if not self.c.active_head:
            return self._passive_search(s, look, target_missing)
        if wide_now and target_missing:
            return self._widen(s, look)
        if s.widen_from is not None:
            self._carry_gaze_over(s, look)
        if s.wide and not s.gaze_on_pair and not target_missing \
                and not self._reference_missing(look) and s.gaze.substep >= 3:
            # Both corners seen once the gaze has learned the head's image
            # Jacobians here (on the target): the pair is gazed at from now
            # on with them (a probing turn could push a reference just inside
            # the border out again).
            s.gaze = GazeState(substep=3, G=dict(s.gaze.G))
            s.gaze_on_pair = True
        if s.gaze_on_pair:
            action = self.gaze.to_pair(s.gaze, look, "search", self.PAIR_MARGIN_PX,
                                       self._half_height_px)
        else:
            # At the widest, with the reference not yet seen: the target to
            # the image centre, where the view around it is widest.
            action = self.gaze.act(s.gaze, look, "search", 0.0 if s.wide else None)
        if action is not None:
            return action
        if not self._reference_missing(look):
            s.reference_missed = 0
        elif s.wide:
            # At the widest with the target centred: the reference is given
            # servo.lost_track_looks looks to appear.
            s.reference_missed += 1
            if s.reference_missed >= self.c.lost_track_looks:
                return self._reference_out_of_view(look)
            return LookAgain("search")
        self._enter(s, "probe")
        return LookAgain("probe")

    def _passive_search(self, s, look, target_missing: bool) -> Action:
        """A fixed head's search: both corners must already be in view."""
        if target_missing:
            return target_out_of_view(look)
        if self._reference_missing(look):
            return self._reference_out_of_view(look)
        self._enter(s, "probe")
        return self._probe(s, look)

    @staticmethod
    def _reference_missing(look: Look) -> bool:
        return any(look.reference_uv.get(c) is None for c in CAMERAS)

    @staticmethod
    def _reference_out_of_view(look: Look) -> Fail:
        reasons = ", ".join(f"{c}: {look.reference_reason.get(c) or 'not found'}"
                            for c in CAMERAS if look.reference_uv.get(c) is None)
        return Fail(REFERENCE_OUT_OF_VIEW, reasons)

    def _gaze(self, s, look) -> Action:
        action = self.gaze.act(s.gaze, look, s.stage)
        if action is not None:
            return action
        if s.stage == "fixate":
            s.fixated = True
        self._enter(s, "probe")
        return LookAgain("probe")

    def _probe(self, s, look) -> Action:
        if not self._reference_missing(look):
            s.reference_missed = 0
        if look.u is None:
            if self._can_widen and not s.wide and self._reference_missing(look):
                # The search put the target at its goal, and the reference is
                # not in both images (or a probing step took it out), look
                # after look: the search goes wide (in place of the
                # lost_track those looks would end in).
                s.reference_missed += 1
                if s.reference_missed >= self.c.lost_track_looks:
                    return self._widen(s, look)
            return LookAgain(s.stage, unusable=look.u_reason)
        s.probe_u.append(np.asarray(look.u))
        s.probe_w.append(_target_terms(look))
        s.probe_s.append(look.time_s)
        if len(s.probe_u) <= 3:
            move = np.zeros(3)
            move[PROBE_AXES[len(s.probe_u) - 1]] = self.law.probe_step_m
            s.probe_moves.append(move)
            return MoveArm("probe", move)
        du = np.column_stack([b - a for a, b in zip(s.probe_u[:-1], s.probe_u[1:])])
        target_du = None
        if all(w is not None for w in s.probe_w):
            target_du = np.column_stack([b - a for a, b in zip(s.probe_w[:-1], s.probe_w[1:])])
        return self._learn(s, "probed", LearnFromProbes(
            du, np.column_stack(s.probe_moves), target_du=target_du,
            dt_s=np.diff(s.probe_s)))

    def _learn(self, s, then: str, step) -> Learn:
        s.awaiting = then
        return Learn(s.stage, step)

    def _probed(self, s, look) -> Action:
        """J learned from the probes."""
        if failure := self._check_condition(s):
            return failure
        s.errors_px = []
        self._enter(s, "refine" if s.local_probe else "approach")
        return self._servo(s, look)

    def _zoomed(self, s, look) -> Action:
        if s.wide:
            # The head turned before the zoom: J is learned afresh at the new
            # focal length (near the target after the last stage).
            if not s.zoom_plan_mm:
                return self._learn_near_target(s, look)
            self._enter(s, "probe")
            return self._probe(s, look)
        if look.u is None or not np.isfinite(look.target_size_px):
            return LookAgain(s.stage, unusable=look.u_reason or "target size not measured")
        k = zoom_factor(s.size_before_px, look.target_size_px)
        return self._learn(s, "rescaled", RescaleForZoom(k))

    def _rescaled(self, s, look) -> Action:
        """J rescaled by the zoom's k."""
        s.last_u, s.last_move_m, s.errors_px = None, None, []
        s.target_uv_rate = {}
        self._enter(s, "approach")
        return self._servo(s, look)

    def _learn_near_target(self, s, look) -> Action:
        """The lenses at their final focal length, the corners close: learn J
        afresh there (after fixating, for the fixating head) and refine."""
        s.local_probe = True
        if self.c.fixate and not s.fixated:
            self._enter(s, "fixate")
            return self._gaze(s, look)
        self._enter(s, "probe")
        return self._probe(s, look)

    def _final(self, s, look) -> Action:
        s.final_u = final_look_u(look)
        return Done()

    def _check_condition(self, s) -> Fail | None:
        s.jacobian_condition = condition_number(s.estimate.J)
        if not s.jacobian_condition <= self.law.max_condition:
            return Fail(ILL_CONDITIONED, f"condition {s.jacobian_condition:.0f}")
        return None

    def _servo(self, s, look) -> Action:
        if look.u is None and s.wide and s.stage == "approach":
            if (step := self._image_plane_step(s, look)) is not None:
                return step
        if look.u is None:
            return LookAgain(s.stage, unusable=look.u_reason)
        u = np.asarray(look.u)
        if s.last_u is not None and s.last_move_m is not None:
            w = _target_terms(look)
            dt = look.time_s - s.last_look_s
            s.cycle_s = dt
            s.target_uv_rate = smoothed_image_rates(s.target_uv_rate, s.last_target_uv,
                                                    look.target_uv, dt, TARGET_RATE_SMOOTHING)
            moved = s.last_move_m
            if s.continuous and s.flange_at_look_m is not None \
                    and s.last_flange_at_look_m is not None:
                moved = s.flange_at_look_m - s.last_flange_at_look_m
            step = LearnFromStep(moved, u - s.last_u,
                                 target_du=(None if w is None or s.last_target_w is None
                                            else w - s.last_target_w), dt_s=dt)
            s.last_u, s.last_move_m = None, None
            return self._learn(s, "stepped", step)
        J = s.estimate.J
        offset = self._approach_offset(s)
        error = u - offset_goal(J, offset)
        size = float(np.abs(error).max())
        s.errors_px.append(size)
        pursuing = s.stage == PURSUIT_STAGE
        if not pursuing and stalled(s.errors_px, self.c.no_progress_steps):
            if s.reprobes >= self.estimator.reprobes():
                return Fail(NO_PROGRESS)
            s.reprobes += 1  # J has gone stale: learn it afresh
            self._enter(s, "probe")
            return self._probe(s, look)
        if s.stage == "approach" and size < self._zoom_trigger_px(s):
            if s.zoom_plan_mm and s.wide:
                self._enter(s, "regaze")
                return self._regaze(s, look)
            if s.zoom_plan_mm:
                s.size_before_px = look.target_size_px
                s.stage = "zoom"
                return Zoom("zoom", s.zoom_plan_mm.pop(0))
            return self._learn_near_target(s, look)
        s.iterations += 1
        held = s.now_s - s.pursuit_started_s >= s.pursuit_s   # False before it began
        target = self._predicted_change(s)
        if s.stage == "refine" and size < self.c.converged_px and s.pursuit_s > 0 and not held:
            # Acquired (or again, after a search): hold it there for the
            # pursuit's time, counted from the first acquisition.
            if not np.isfinite(s.pursuit_started_s):
                s.pursuit_started_s = s.now_s
            s.stage, pursuing = PURSUIT_STAGE, True
        if (s.stage == "refine" and size < self.c.converged_px) or (pursuing and held):
            # Visual feedback off: one last move, offset removed, against
            # where the target is predicted to be once it ends.
            s.stage = FINAL_STAGE
            return MoveArm(FINAL_STAGE, servo_displacement(
                J, u if target is None else u + target, np.zeros(3), 1.0, 1.0))
        s.last_u, s.last_target_w, s.last_look_s = u, _target_terms(look), look.time_s
        s.last_flange_at_look_m = s.flange_at_look_m
        s.last_target_uv = {c: None if look.target_uv.get(c) is None
                            else np.array(look.target_uv[c], float) for c in CAMERAS}
        move = servo_displacement(J, u, offset_goal(J, offset), self.c.gain, np.inf)
        if target is not None:
            # The target's predicted change over the loop's period, met in
            # full (the Gauss-Newton step of Piepmeier et al. 2004).
            move = move + np.linalg.solve(J, target)
        s.last_move_m = capped_step(move, self.c.max_step_m)
        return MoveArm(s.stage, s.last_move_m, settle=not s.continuous)

    @staticmethod
    def _predicted_change(s) -> np.ndarray | None:
        """The pseudo-image's change over the loop's period that the
        estimator predicts of the target, px (None where it predicts none)."""
        if s.estimate is None or s.estimate.du_dt is None or not np.isfinite(s.cycle_s):
            return None
        return np.asarray(s.estimate.du_dt, float) * s.cycle_s

    def _stepped(self, s, look) -> Action:
        """J refined by the last servo step: the step's look decides the next."""
        if failure := self._check_condition(s):
            return failure
        return self._servo(s, look)


@register_control_law(default=True)
@dc.dataclass
class Uncalibrated(ControlLaw):
    """The paper's method: no calibration, J learned on line by
    ``servo.estimator`` (YAML: ``!Uncalibrated {}``, its knobs as fields,
    ``!Uncalibrated {zoom_step_mm: 5}``)."""

    # Length of each of the three orthogonal probing moves, m.
    probe_step_m: float = positive(0.01)
    # Zoom in stages of at most this much, each once the corners are close, mm.
    zoom_step_mm: float = positive(10.0)
    # Next zoom stage once the servo error is below this, px.
    zoom_trigger_px: float = positive(6.0)
    # A Jacobian whose condition number exceeds this is refused.
    max_condition: float = positive(200.0)
    # The wide search: when the target is missing from an image at the
    # search, or the reference stays out of one for servo.lost_track_looks
    # looks once the search has put the target at its goal, zoom out to the
    # lens's widest focal length and search there, the target centred; fail
    # as reference_out_of_view if the reference is still not in both images
    # after servo.lost_track_looks looks. After such a start, before each
    # zoom stage the head gazes again (the corners are close by then) and J
    # is learned afresh at the new focal length, so the pair stays in view
    # while the lenses zoom in by up to 6x.
    wide_search: bool = True
    # How many times the servo may search again (and learn J afresh) when
    # the head moved behind its back or the target left the view.
    max_recoveries: int = integer_at_least(2, 0)

    fixed_head: typing.ClassVar[bool] = True
    learns_jacobian: typing.ClassVar[bool] = True
    zooms: typing.ClassVar[bool] = True
    fixates: typing.ClassVar[bool] = True
    pursues: typing.ClassVar[bool] = True
    description: typing.ClassVar[str] = (
        "`uncalibrated`, the paper's method: the relative stereo disparity and a Jacobian "
        "learned on line, no calibration.")

    def method_name(self) -> str:
        return "uncalibrated"

    def make_controller(self, servo: ServoConfig, head: HeadFacts) -> UncalibratedController:
        estimator = (head.estimator if head.estimator is not None
                     else make_estimator(servo.estimator))
        return UncalibratedController(servo, estimator,
                                      head.initial_focal_mm, head.widest_focal_mm,
                                      head.image_size_px, law=self)
