"""The look-and-move executor, as plain Python (no Drake types).

It commands a move (arm, pan-tilt or zoom), waits until the arm has settled
(and the zoom has run), checks the move (reach, joint limits), asks the
cameras for one stereo pair, and hands the look to its controller, which says
what to do next. A controller that learns (``Learn``) has its learning step
put on ``Memory.learning`` for the Jacobian estimator, and is given the same
look again once the estimator's answer (``tick``'s ``model``) covers it. It
owns the stage and look time-outs, the count of unusable looks, and the
trial's log; any controller (``servo.protocol.Controller``) plugs in.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Any

import numpy as np

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.look_validation import (OFF_PREDICTION, TARGET_MOVED, Refusal,
                                                   ValidationLimits,
                                                   ValidationState, consensus_look, validate)
from activeeye_drake.servo.protocol import (CONTACT, DISKS_TOUCHING, DONE, FAILED, FINAL_STAGE,
                                            JOINT_LIMIT, LENS_SHORT,
                                            LOST_TRACK, NO_FRAMES, NON_FINITE, OUT_OF_REACH,
                                            TIMEOUT, Action, Controller, Done, Fail,
                                            Failure, JacobianModel, Learn, LearningRequest, Look,
                                            LookAgain, MoveArm, PURSUIT_STAGE, Situation,
                                            TurnHead, Zoom,
                                            action_problem)
from activeeye_drake.servo_math import zoom_factor
from activeeye_drake.values import CopiesContainers, frozen_array


@dc.dataclass
class Memory(CopiesContainers):
    """Everything the executor remembers; lives in the supervisor's abstract state."""

    p_WE_command: np.ndarray            # commanded flange position, m
    pan_tilt_command: dict              # camera -> (pan, tilt) rad
    focal_command_mm: float
    initial_focal_mm: float
    controller: Any                     # the controller's own state dataclass
    stage: str = "search"
    failure: Failure | None = None      # why the trial failed, once it has
    stage_started_s: float = 0.0
    pending: str = "look"               # "look", "move", "model" or ""
    pending_since_s: float = 0.0
    zoom_ready_s: float = 0.0
    look_id: int = 0
    looks: int = 0
    pursuit_looks: int = 0              # of those, in the pursuit (not limited)
    unusable_looks: int = 0             # in a row
    rejected_looks: int = 0             # in a row, by look validation
    validation: ValidationState = dc.field(default_factory=ValidationState)
    consensus: list = dc.field(default_factory=list)   # looks at this pose, for the median
    # The learning step last sent to the Jacobian estimator, and the look
    # (and when it was taken) the controller is given again with its answer.
    learning: LearningRequest = dc.field(default_factory=LearningRequest)
    held_look: Look | None = None
    # Records for the trial's report.
    zooms: list = dc.field(default_factory=list)       # dicts: from/to mm, k_measured, times
    stage_log: list = dc.field(default_factory=list)   # (stage, start time s)
    # The disks touching in the final move, as the goal can have them
    # (DISKS_TOUCHING, '' if they did not), and when they first did, s: the
    # move goes on and the trial's record judges it (trial.trial_record).
    final_contact: str = ""
    final_contact_s: float = float("nan")
    # Continuous servoing (servo.continuous): whether the pending move looks
    # without settling, and the flange's measured positions at the latest
    # ticks ((t s, p (3,) m), what a look's capture time is placed in).
    continuous_move: bool = False
    flange_track: list = dc.field(default_factory=list)

    @property
    def reason(self) -> str:
        """Why the trial failed, for people ('' while it has not)."""
        return "" if self.failure is None else str(self.failure)

    @property
    def finished(self) -> bool:
        return self.stage in (DONE, FAILED)


def new_memory(controller: Controller, p_WE: np.ndarray, pan_tilt: dict,
               focal_mm: float) -> Memory:
    memory = Memory(p_WE_command=np.array(p_WE, float),
                    pan_tilt_command={k: np.array(v, float) for k, v in pan_tilt.items()},
                    focal_command_mm=focal_mm, initial_focal_mm=focal_mm,
                    controller=controller.initial_state())
    memory.stage = memory.controller.stage
    memory.stage_log.append((memory.stage, 0.0))
    return memory


def flange_at(track: list, time_s: float) -> np.ndarray:
    """The flange's measured position at ``time_s``, interpolated between
    the ticks of ``track`` ((t, p) in order; the nearest end outside them)."""
    times = np.array([t for t, _ in track])
    points = np.array([p for _, p in track])
    return np.array([np.interp(time_s, times, points[:, i]) for i in range(3)])


def pinned_joints(q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  margin_rad: float) -> np.ndarray:
    """Indices of the joints within ``margin_rad`` of a limit."""
    return np.flatnonzero((q - lower < margin_rad) | (upper - q < margin_rad))


class LookAndMoveExecutor:
    """Advances a Memory by one supervisor tick, running ``controller``."""

    # How many looks at one pose a consensus is sought among (the latest).
    CONSENSUS_KEPT = 8
    # How many ticks' flange positions continuous servoing keeps.
    FLANGE_TRACK_KEPT = 50

    def __init__(self, config: ServoConfig, zoom_rate_mm_per_s: float, controller: Controller,
                 validation: ValidationLimits | None = None, final_move_error_m: float = 0.0,
                 pursuit_s: float = 0.0):
        """``validation``: the limits looks are checked against before a
        controller sees them (``servo.look_validation``); None checks none.
        ``final_move_error_m``: how far above its command (world Z, m) the
        arm ends the final move (arm_effects.offset_removal_error times the
        approach offset): the arm's, unseen by the controller.
        ``pursuit_s``: how long the task holds the reference corner against
        the target once acquired (trial.pursuit_s); its stage's time-out
        is that much longer."""
        self.c = config
        self.pursuit_s = pursuit_s
        self.zoom_rate = zoom_rate_mm_per_s
        self.controller = controller
        self.validation = validation
        self.final_move_error_m = final_move_error_m

    def tick(self, m: Memory, t: float, look: Look | None, q: np.ndarray, v: np.ndarray,
             q_limits: tuple[np.ndarray, np.ndarray], p_WE_measured: np.ndarray,
             contact: str = "", model: JacobianModel | None = None) -> None:
        """``q_limits`` are the limits differential IK keeps the joints inside;
        ``contact`` names bodies of the task found touching ('' when none):
        it ends the trial, but for the disks touching in the final move, which
        the goal itself can need (Memory.final_contact);
        ``model``: the Jacobian estimator's latest answer."""
        if m.finished:
            return
        if self.c.continuous:
            m.flange_track = (m.flange_track + [(t, np.array(p_WE_measured, float))])[
                -self.FLANGE_TRACK_KEPT:]
        if contact:
            if not (m.stage == FINAL_STAGE and contact == DISKS_TOUCHING):
                return self._fail(m, t, CONTACT, contact)
            if not m.final_contact:
                m.final_contact, m.final_contact_s = contact, t
        if t - m.stage_started_s > self.c.stage_timeout_s + (
                self.pursuit_s if m.stage == PURSUIT_STAGE else 0.0):
            return self._fail(m, t, TIMEOUT, f"in stage {m.stage}")
        if m.pending == "move" and m.continuous_move:
            # Continuous: the next look a fixed time after the command.
            if t - m.pending_since_s >= self.c.continuous_period_s - 1e-9:
                self._request_look(m, t)
            return
        if m.pending == "move":
            short_m = float(np.linalg.norm(p_WE_measured - m.p_WE_command))
            if not self._settled(m, t, v, short_m):
                return
            if short_m > self.c.reach_tolerance_m:
                # Stopped short: a joint held at its limit, or beyond reach.
                pinned = pinned_joints(q, *q_limits, np.radians(self.c.joint_limit_check_deg))
                return self._fail(m, t, JOINT_LIMIT if pinned.size else OUT_OF_REACH)
            self._request_look(m, t)
            return
        if m.pending == "model":
            if model is None or model.learned < m.learning.number:
                if t - m.pending_since_s > self.c.look_timeout_s:
                    return self._fail(m, t, TIMEOUT, "the Jacobian estimator did not answer "
                                                     f"learning step {m.learning.number}")
                return
            look, m.held_look, m.pending = m.held_look, None, ""
            return self._apply(m, t, look, self.controller.act(
                m.controller, look, self._situation(m, t, model, look=look)), q=q)
        if m.pending == "look":
            if look is None or not look.time_s >= m.pending_since_s:
                if t - m.pending_since_s > self.c.look_timeout_s:
                    return self._fail(m, t, *self._why_no_look(m, look))
                return
            m.pending = ""
            m.looks += 1
            # A pursuit's looks are its task's, not a search for convergence.
            m.pursuit_looks += m.stage == PURSUIT_STAGE
            if m.looks - m.pursuit_looks > self.c.max_looks:
                return self._fail(m, t, TIMEOUT, f"more than {self.c.max_looks} looks")
            corrupted = look.non_finite()
            if corrupted:
                return self._apply(m, t, look, LookAgain(m.stage, unusable=corrupted),
                                   lost_track=NON_FINITE)
            if self.validation is not None:
                if m.validation.outliers and self.c.consensus_looks > 1:
                    # The stream has shown outliers: decide from the looks
                    # at this pose that agree with each other.
                    m.consensus = (m.consensus + [look])[-self.CONSENSUS_KEPT:]
                    agreed = (consensus_look(m.consensus, self.validation)
                              if len(m.consensus) >= self.c.consensus_looks else None)
                    if agreed is None:
                        m.rejected_looks += 1
                        if m.rejected_looks >= self.c.rejected_looks_limit:
                            return self._fail(m, t, LOST_TRACK, f"{m.rejected_looks} looks "
                                                                "in a row without a consensus")
                        self._request_look(m, t)
                        return
                    look = agreed
                expects = getattr(self.controller, "target_motion", None)
                rejected = validate(self.validation, m.validation, look,
                                    self.controller.prediction(m.controller),
                                    m.focal_command_mm,
                                    None if expects is None else expects(m.controller))
                if rejected:
                    m.rejected_looks += 1
                    if m.rejected_looks >= self.c.rejected_looks_limit:
                        return self._fail(m, t, LOST_TRACK, f"{m.rejected_looks} looks in a "
                                                            f"row rejected, the last: {rejected}")
                    self._request_look(m, t)
                    return
                m.rejected_looks = 0
                m.consensus = []
            short = self._log_zoom_end(m, look)
            if short:
                return self._fail(m, t, LENS_SHORT, short)
            disturbed, refuted = self._disturbance(m.validation.confirmed)
            m.validation.confirmed = None
            self._apply(m, t, look, self.controller.act(
                m.controller, look, self._situation(m, t, model, disturbed, refuted, look)),
                q=q)

    def waits_until_s(self, m: Memory, motion_end_s: float, stopped_short_m: float,
                      look_delivered_s: float, model_answered_s: float) -> float:
        """The time until which :meth:`tick` leaves ``m`` as it is, for a
        runner that simulates only the instants where something happens (the
        kinematic level): a tick strictly after it may act, none before it
        would. Given: when the arm, head and lenses come to rest
        (``motion_end_s``) and how far short of its command the arm then
        stands (``stopped_short_m``), when both cameras' observations taken
        after the pending request arrived (``look_delivered_s``) and when the
        estimator answered the pending learning step (``model_answered_s``),
        inf until they have. Contact is the runner's to find. For an ended
        trial: when the supervisor stops the simulation."""
        c = self.c
        # Where a tick at a time or after it acts, a hair before it.
        early = 1e-6
        if m.finished:
            return m.stage_started_s + c.rest_s - early
        until = m.stage_started_s + c.stage_timeout_s + (
            self.pursuit_s if m.stage == PURSUIT_STAGE else 0.0)
        if m.pending == "move" and m.continuous_move:
            until = min(until, m.pending_since_s + c.continuous_period_s - early)
        elif m.pending == "move":
            ready = max(m.pending_since_s + c.min_settle_s, m.zoom_ready_s, motion_end_s)
            if stopped_short_m >= c.settle_position_m:
                ready = max(ready, m.pending_since_s + c.settle_wait_s)
            until = min(until, ready - early)
        elif m.pending == "look":
            until = min(until, look_delivered_s, m.pending_since_s + c.look_timeout_s)
        elif m.pending == "model":
            until = min(until, model_answered_s, m.pending_since_s + c.look_timeout_s)
        return until

    def _situation(self, m: Memory, t: float, model: JacobianModel | None,
                   disturbed: str = "", refuted: bool = False,
                   look: Look | None = None) -> Situation:
        return Situation(time_s=t, flange_command_m=m.p_WE_command,
                         continuous=self.c.continuous,
                         flange_at_look_m=(None if look is None or not self.c.continuous
                                           else flange_at(m.flange_track, look.time_s)),
                         focal_command_mm=m.focal_command_mm,
                         initial_focal_mm=m.initial_focal_mm, disturbed=disturbed,
                         model_refuted=refuted,
                         estimate=None if model is None else model.estimate,
                         pursuit_s=self.pursuit_s)

    def _disturbance(self, confirmed: Refusal | None) -> tuple[str, bool]:
        """What a change look validation saw twice tells the controller: why
        the head moved behind its back (the target jumped further than
        ``servo.disturbance_px`` without a command; '' for a smaller jump: the
        last accepted look was the outlier, or a bump the estimator follows),
        and whether its model is wrong (the prediction failed twice)."""
        if confirmed is None:
            return "", False
        if confirmed.reason == TARGET_MOVED and confirmed.jump_px > self.c.disturbance_px:
            return (f"the target jumped {confirmed.jump_px:.0f} px in {confirmed.camera} "
                    "without a command"), False
        return "", confirmed.reason == OFF_PREDICTION

    # ---- actions --------------------------------------------------------
    def _why_no_look(self, m: Memory, look: Look | None) -> tuple[str, str]:
        """The look timed out: which camera gave nothing new, and whether it
        ever delivered a frame."""
        times = look.camera_time_s if look is not None else {}
        never = [c for c, time_s in times.items() if np.isnan(time_s)]
        if never:
            return NO_FRAMES, ", ".join(never)
        stale = [c for c, time_s in times.items() if not time_s >= m.pending_since_s]
        return LOST_TRACK, "no new observation" + (f" from {', '.join(stale)}" if stale else "")

    def _apply(self, m: Memory, t: float, look: Look, action: Action,
               lost_track: str = LOST_TRACK, q: np.ndarray | None = None) -> None:
        """Carries out a controller's ``action`` at time ``t``; ``q``: the
        arm's joint positions as measured now (a learning step is stamped
        with them)."""
        problem = action_problem(action)
        if problem is not None:
            return self._fail(m, t, *problem)
        if isinstance(action, Fail):
            return self._fail(m, t, action.code, action.detail)
        self._set_stage(m, t, action.stage)
        m.continuous_move = (isinstance(action, MoveArm) and self.c.continuous
                             and not action.settle)
        if isinstance(action, LookAgain) and action.unusable:
            m.unusable_looks += 1
            if m.unusable_looks >= self.c.lost_track_looks:
                return self._fail(m, t, lost_track, action.unusable)
        else:
            m.unusable_looks = 0
        if isinstance(action, Done):
            m.pending = ""
        elif isinstance(action, Learn):
            step = dc.replace(action.step, time_s=t,
                              flange_m=frozen_array(np.array(m.p_WE_command, float)),
                              q_rad=None if q is None else frozen_array(np.array(q, float)))
            m.learning = LearningRequest(m.learning.number + 1, step)
            m.held_look = look
            m.pending, m.pending_since_s = "model", t
        elif isinstance(action, LookAgain):
            self._request_look(m, t)
        elif isinstance(action, MoveArm):
            base = m.p_WE_command
            if m.continuous_move and m.flange_track:
                # From where the arm was when it looked (it has moved on since).
                base = flange_at(m.flange_track, look.time_s)
            m.p_WE_command = base + np.asarray(action.move_m, float)
            if action.stage == FINAL_STAGE and self.final_move_error_m:
                m.p_WE_command = m.p_WE_command + np.array([0.0, 0.0, self.final_move_error_m])
            m.pending, m.pending_since_s = "move", t
            m.validation.commanded_arm(action.move_m)
        elif isinstance(action, TurnHead):
            for camera, turn in action.turn_rad.items():
                m.pan_tilt_command[camera] = m.pan_tilt_command[camera] + turn
            m.pending, m.pending_since_s = "move", t
            m.validation.commanded_head()
        elif isinstance(action, Zoom):
            m.validation.commanded_head()
            m.zooms.append(dict(from_mm=m.focal_command_mm, to_mm=action.to_mm,
                                size_before_px=look.target_size_px, start_s=look.time_s,
                                sizes_before_px=dict(look.target_sizes_px)))
            m.zoom_ready_s = t + self.zoom_time_s(m.focal_command_mm, action.to_mm)
            m.focal_command_mm = action.to_mm
            m.pending, m.pending_since_s = "move", t
        else:
            raise TypeError(f"a controller returned {action!r}, which is not an action")

    def zoom_time_s(self, from_mm: float, to_mm: float) -> float:
        """How long the lenses take to go from one command to another: the
        nominal travel, lengthened for a lens that is up to
        ``zoom_travel_margin`` longer than nominal (its motor runs further at
        the same rate), plus ``zoom_settle_s``."""
        travel = abs(to_mm - from_mm) / self.zoom_rate
        return travel * (1.0 + self.c.zoom_travel_margin) + self.c.zoom_settle_s

    def _log_zoom_end(self, m: Memory, look: Look) -> str:
        """The first look after a zoom that measured the target's size gives
        its k (the record compares it with the truth). Returns what is wrong
        when a camera's k is more than ``zoom_check_tolerance`` from the
        commanded ratio: a lens that did not get to its command ('' else)."""
        if not m.zooms or "end_s" in m.zooms[-1] or not np.isfinite(look.target_size_px):
            return ""
        zoom = m.zooms[-1]
        if not (np.isfinite(zoom["size_before_px"]) and zoom["size_before_px"] > 0):
            return ""
        zoom.update(k_measured=zoom_factor(zoom["size_before_px"], look.target_size_px),
                    size_after_px=look.target_size_px, end_s=look.time_s)
        k_commanded = zoom["to_mm"] / zoom["from_mm"]
        for camera, before in zoom.get("sizes_before_px", {}).items():
            after = look.target_sizes_px.get(camera, float("nan"))
            if not (np.isfinite(before) and before > 0 and np.isfinite(after)):
                continue
            k = zoom_factor(before, after)
            if abs(k / k_commanded - 1.0) > self.c.zoom_check_tolerance:
                return (f"{camera}: k measured {k:.3f}, commanded {k_commanded:.3f} "
                        f"({zoom['from_mm']:.1f} -> {zoom['to_mm']:.1f} mm)")
        return ""

    def _set_stage(self, m: Memory, t: float, stage: str) -> None:
        if stage != m.stage:
            m.stage, m.stage_started_s = stage, t
            m.stage_log.append((stage, t))

    def _request_look(self, m: Memory, t: float) -> None:
        m.look_id += 1
        m.pending, m.pending_since_s = "look", t

    def _settled(self, m: Memory, t: float, v: np.ndarray, position_error_m: float) -> bool:
        """The arm has settled: slow, and at its commanded position (by its
        own joint sensing) or stopped short of it for ``settle_wait_s``, when
        the reach check decides. A look taken while the arm still creeps
        towards its command sees it short of where the servo thinks it is,
        and the next move (the final one too) overshoots by that much."""
        if t - m.pending_since_s < self.c.min_settle_s or t < m.zoom_ready_s:
            return False
        if float(np.abs(v).max()) >= self.c.settle_speed_rad_s:
            return False
        return (position_error_m < self.c.settle_position_m
                or t - m.pending_since_s >= self.c.settle_wait_s)

    def _fail(self, m: Memory, t: float, code: str, detail: str = "") -> None:
        m.failure = Failure(code, detail)
        m.stage, m.stage_started_s = FAILED, t
        m.stage_log.append((FAILED, t))
        m.pending = ""
