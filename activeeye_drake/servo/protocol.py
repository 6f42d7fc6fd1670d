"""What the look-and-move executor and its controllers say to each other.

A controller is given each look (one stereo pair's measurements) and the
executor's situation (its commands, the time), and returns an action: move the
arm, turn the head, zoom, look again, done, or fail with a reason. It keeps its
own state dataclass, which the executor holds for it. A Jacobian estimator
learns the image-to-robot model ``u = J (T - F)`` from probing moves and the
servo's own steps; its estimates are immutable values.
"""

from __future__ import annotations

import dataclasses as dc
from typing import Any, Protocol

import numpy as np

from activeeye_drake.values import SharedOnCopy

DONE, FAILED = "done", "failed"
CAMERAS = ("left_camera", "right_camera")

# Failure reasons.
LOST_TRACK = "lost_track"
ILL_CONDITIONED = "ill_conditioned_jacobian"
NO_PROGRESS = "no_progress"
JOINT_LIMIT = "joint_limit"
OUT_OF_REACH = "target_out_of_reach"
OUT_OF_VIEW = "target_out_of_view"
REFERENCE_OUT_OF_VIEW = "reference_out_of_view"
TIMEOUT = "timeout"
NO_FRAMES = "no_frames"
NON_FINITE = "non_finite_observation"
# A controller's command that is not a finite number where one is needed (a
# move, a turn, a zoom): refused before it reaches the arm or the head.
NON_FINITE_COMMAND = "non_finite_command"
# What a controller returned is not an action.
NOT_AN_ACTION = "not_an_action"
LENS_SHORT = "lens_short_of_command"
CONTACT = "contact"
# The stage of a law's blind final move (its MoveArm's stage): the move that
# brings the corners together, where the two disks may touch as the goal
# itself has them (DISKS_TOUCHING).
FINAL_STAGE = "final"
# The stage of a law that holds the reference corner against a moving target
# once it has acquired it (trial.pursuit_s), before its final move.
PURSUIT_STAGE = "pursue"
# A pursuit whose ground-truth error over the hold lies outside the
# one-pixel bound (the trial's record judges it).
NOT_HELD = "not_held"
# The contact the task's goal can need: the disk the arm holds with the
# target disk (task_contact.name_task_contact's name for it). At the paper's
# goal their extrapolated corners coincide, leaving 2 (sqrt 2 - 1) r between
# rounded corners of radius r: none for sharp ones.
DISKS_TOUCHING = "reference_disk with target_disk"
# A campaign trial that raised (the campaign records it and goes on).
CRASHED = "crashed"
# A trial stopped at trial.wall_time_limit_s of wall-clock time.
WALL_TIME_LIMIT = "wall_time_limit"


@dc.dataclass(frozen=True)
class Look(SharedOnCopy):
    """One stereo pair's measurements, as the executor receives them."""

    time_s: float
    # Pseudo-image u (3,) or None with a reason.
    u: np.ndarray | None
    u_reason: str
    # Per camera: the target corner (centred px) or None, and its reason.
    target_uv: dict
    target_reason: dict
    # The target's apparent size in the left image, px (NaN if not measured).
    target_size_px: float
    # Per camera: the reference corner (centred px) or None, and its reason.
    reference_uv: dict = dc.field(default_factory=dict)
    reference_reason: dict = dc.field(default_factory=dict)
    # Per camera: the time of its observation (NaN: it never delivered one)
    # and the target's apparent size, px (NaN if not measured).
    camera_time_s: dict = dc.field(default_factory=dict)
    target_sizes_px: dict = dc.field(default_factory=dict)

    def non_finite(self) -> str:
        """What in the look is NaN or infinite ('' when nothing is): a
        tracker's corrupted output must never reach a controller."""
        for name, corners in (("target", self.target_uv), ("reference", self.reference_uv)):
            for camera, uv in corners.items():
                if uv is not None and not np.all(np.isfinite(uv)):
                    return f"{camera} {name} corner {np.asarray(uv).tolist()}"
        if self.u is not None and not np.all(np.isfinite(self.u)):
            return f"u {np.asarray(self.u).tolist()}"
        if np.isinf(self.target_size_px):
            return f"target size {self.target_size_px}"
        return ""


@dc.dataclass(frozen=True)
class HeadFacts:
    """What a control law may know of the rig when it is built: the lens's
    specification and the image size (never a calibration), and the trial's
    Jacobian estimator."""

    initial_focal_mm: float
    # The lens's shortest focal length, where a wide search looks.
    widest_focal_mm: float
    image_size_px: tuple = (640, 480)
    # The estimator the trial's estimator block runs (None: the law makes
    # its own from servo.estimator, as a test without a Diagram does). A law
    # that learns J reads what it allows (reprobes); nothing is learned here.
    estimator: Any = None


@dc.dataclass(frozen=True)
class Situation(SharedOnCopy):
    """What a controller may know of the executor when it decides: its own
    commands (never the cameras' intrinsics, poses or true focal length)."""

    time_s: float
    flange_command_m: np.ndarray      # the commanded flange position, m
    focal_command_mm: float           # the lenses' current command
    initial_focal_mm: float           # the command the trial started at
    # Why the head is known to have moved behind the servo's back ('' if it
    # is not): look validation saw the target jump without a command, twice.
    disturbed: str = ""
    # Look validation saw the controller's prediction fail on two looks that
    # agree with each other: its model is wrong, not the looks.
    model_refuted: bool = False
    # The Jacobian estimator's latest estimate (None before it has one).
    estimate: "JacobianEstimate | None" = None
    # How long the task holds the reference corner against the target once
    # acquired, s (trial.pursuit_s; 0: not at all, the paper's task).
    pursuit_s: float = 0.0
    # The executor servoes continuously (servo.continuous), and where the
    # flange was, by the arm's own joint sensing, when the look was taken, m.
    continuous: bool = False
    flange_at_look_m: np.ndarray | None = None


# ---- actions -------------------------------------------------------------
# Each names the stage the controller is in once it has decided (the stage the
# next look belongs to): the executor logs stage changes and times each stage.

@dc.dataclass(frozen=True)
class MoveArm:
    """Move the flange (and so the reference corner) by ``move_m``, then look.
    ``settle``: the look waits for the arm to settle (look and move); False
    lets a continuous executor (``servo.continuous``) look while the arm
    still moves, the move then taken from where the arm was at the look
    (``Situation.flange_at_look_m``)."""

    stage: str
    move_m: np.ndarray
    settle: bool = True


@dc.dataclass(frozen=True)
class TurnHead:
    """Turn each camera's pan-tilt unit by ``turn_rad[camera]`` (pan, tilt), then look."""

    stage: str
    turn_rad: dict


@dc.dataclass(frozen=True)
class Zoom:
    """Drive both lenses to ``to_mm``, then look."""

    stage: str
    to_mm: float


@dc.dataclass(frozen=True)
class LookAgain:
    """Look again without moving. With ``unusable`` the look just taken could
    not be used (why): the executor fails the trial with ``lost_track`` after
    ``servo.lost_track_looks`` of those in a row."""

    stage: str
    unusable: str = ""


@dc.dataclass(frozen=True)
class Stamped:
    """When a learning step was sent and where the arm was: the executor
    stamps each step a controller sends (``time_s``, s; ``q_rad``, the arm's
    joint positions as its encoders read them then; ``flange_m``, the
    commanded flange position, m), for an estimator whose J depends on the
    time or the configuration."""

    time_s: float = dc.field(default=float("nan"), kw_only=True)
    q_rad: np.ndarray | None = dc.field(default=None, kw_only=True)
    flange_m: np.ndarray | None = dc.field(default=None, kw_only=True)


@dc.dataclass(frozen=True)
class LearnFromProbes(Stamped):
    """Column i of ``dF`` (3 x n, m) moved the reference corner and changed
    the pseudo-image by column i of ``du`` (3 x n, px): J afresh from them.
    With ``target_du`` (3 x n), the part of each column the target's own
    image motion made, over ``dt_s`` (n,) s (as in LearnFromStep)."""

    du: np.ndarray
    dF: np.ndarray
    target_du: np.ndarray | None = None
    dt_s: np.ndarray | None = None


@dc.dataclass(frozen=True)
class LearnFromStep(Stamped):
    """One servo step moved the reference corner by ``dF`` (3,) m and changed
    the pseudo-image by ``du`` (3,) px: J refined by it. With
    ``target_du``, the part of ``du`` the target's own image motion made
    between the step's two looks (px, the pseudo-image's target terms:
    ``servo_math.target_pseudo_image``), ``dt_s`` apart: what an estimator
    of a moving target's effect reads (None where a camera missed the target)."""

    dF: np.ndarray
    du: np.ndarray
    target_du: np.ndarray | None = None
    dt_s: float = float("nan")


@dc.dataclass(frozen=True)
class RescaleForZoom(Stamped):
    """The lenses zoomed by the measured ``k`` = f'/f: J rescaled (eq. 5)."""

    k: float


LearningStep = LearnFromProbes | LearnFromStep | RescaleForZoom


@dc.dataclass(frozen=True)
class Learn:
    """Send ``step`` to the Jacobian estimator and hold: the controller is
    given the same look again, with the new estimate in its Situation, once
    the estimator has it."""

    stage: str
    step: LearningStep


@dc.dataclass(frozen=True)
class LearningRequest(SharedOnCopy):
    """What the executor puts on the estimator's input: the ``number``-th
    learning step of the trial (0: none yet)."""

    number: int = 0
    step: LearningStep | None = None


@dc.dataclass(frozen=True)
class Done:
    """The servo has ended; the last move's result is its answer."""

    stage: str = DONE


@dc.dataclass(frozen=True)
class Failure:
    """Why a trial failed: one of the failure codes above, and what happened,
    for people (``str`` gives ``code (detail)``)."""

    code: str
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.code} ({self.detail})" if self.detail else self.code

    def record(self) -> dict:
        """The record's fields for it: ``reason`` for people, ``failure`` as data."""
        return dict(reason=str(self), failure=dc.asdict(self))


@dc.dataclass(frozen=True)
class Fail:
    """The trial fails: a failure code and its detail, for people."""

    code: str
    detail: str = ""
    stage: str = FAILED

    @property
    def failure(self) -> Failure:
        return Failure(self.code, self.detail)


Action = MoveArm | TurnHead | Zoom | LookAgain | Learn | Done | Fail


def action_problem(action) -> tuple[str, str] | None:
    """Why a controller's ``action`` cannot be carried out, as (failure code,
    detail naming the command), or None: not an action at all, or a move, a
    turn or a zoom that is not finite (NaN reaching the plant would stop the
    whole process in Drake's own checks, not fail the trial)."""
    if not isinstance(action, (MoveArm, TurnHead, Zoom, LookAgain, Learn, Done, Fail)):
        return NOT_AN_ACTION, f"the controller returned {action!r:.60}"
    if isinstance(action, MoveArm):
        move = np.asarray(action.move_m, float)
        if move.shape != (3,) or not np.all(np.isfinite(move)):
            return NON_FINITE_COMMAND, f"MoveArm move_m = {move.tolist()}"
    if isinstance(action, TurnHead):
        for camera, turn in action.turn_rad.items():
            turn = np.asarray(turn, float)
            if turn.shape != (2,) or not np.all(np.isfinite(turn)):
                return NON_FINITE_COMMAND, f"TurnHead {camera} turn_rad = {turn.tolist()}"
    if isinstance(action, Zoom) and not np.isfinite(float(action.to_mm)):
        return NON_FINITE_COMMAND, f"Zoom to_mm = {action.to_mm}"
    return None


def final_look_u(look: Look) -> np.ndarray | None:
    """The pseudo-image of the look after a controller's final move: visual
    feedback is off by then, so it only records where the move ended."""
    return None if look.u is None else np.asarray(look.u)


@dc.dataclass(frozen=True)
class ControllerSummary:
    """What a trial's record takes from a controller's state."""

    iterations: int
    jacobian_condition: float
    # The pseudo-image seen after the final move, px (None if not measured).
    final_u: np.ndarray | None
    # The controller's final estimate of J (None if it has none).
    J: np.ndarray | None
    estimator: str
    # Whether the search had to go wide (zoom out to the widest focal length).
    wide_search: bool = False
    # Each time the servo searched again after the head moved behind its
    # back (or the target left the view), why.
    recoveries: tuple = ()


class Controller(Protocol):
    """A look-and-move control law."""

    def initial_state(self) -> Any:
        """A fresh state dataclass (the executor holds it), whose ``stage`` is
        the stage the law starts in."""

    def act(self, state: Any, look: Look, situation: Situation) -> Action:
        """Advances ``state`` in place with one look and says what to do next."""

    def summary(self, state: Any) -> ControllerSummary:
        ...

    def prediction(self, state: Any) -> tuple | None:
        """What the next look's pseudo-image should be after the last move:
        ``(u before it, the change the model predicts)``, or None for a law
        with no such model (look validation then skips that check).

        A controller may also say how it expects the target to move in the
        images, ``target_motion(state) -> {camera: (du, dv) px/s} | None``
        (optional: without it, or with None, look validation expects a
        still target)."""


@dc.dataclass(frozen=True)
class JacobianEstimate(SharedOnCopy):
    """An estimator's belief about J: the estimate and whatever the estimator
    carries with it (a covariance), never changed in place."""

    J: np.ndarray
    P: np.ndarray | None = None
    # The steps a windowed estimator fits J to: ((dF (3,), du (3,)), ...).
    steps: tuple = ()
    # Anything else an estimator carries between steps, of any size and
    # shape (a memory of past steps, a filter's extra states); immutable,
    # as the estimate is.
    extra: Any = None
    # The pseudo-image's change per second with the arm still, px/s: a
    # moving target's, where the estimator estimates it (None: it does not,
    # and the law assumes a still target).
    du_dt: np.ndarray | None = None


@dc.dataclass(frozen=True)
class JacobianModel(SharedOnCopy):
    """The estimator's answer: its estimate after the ``learned``-th
    learning step (None before the first)."""

    learned: int = 0
    estimate: JacobianEstimate | None = None
    time_s: float = float("nan")       # when the estimator learned it


class JacobianEstimator(Protocol):
    """Learns J of ``u = J (T - F)`` (px per m). Each method may also take a
    keyword ``step``: the learning step itself (``Stamped``: its time, the
    arm's joint positions), for an estimator whose J depends on them."""

    def initialise(self, du: np.ndarray, dF: np.ndarray) -> JacobianEstimate:
        """From probing moves: column i of ``dF`` (3 x n, m) moved the reference
        corner and changed the pseudo-image by column i of ``du`` (3 x n, px)."""

    def update(self, estimate: JacobianEstimate, dF: np.ndarray,
               du: np.ndarray) -> JacobianEstimate:
        """From one servo step: the reference corner moved by ``dF`` (3,) and the
        pseudo-image changed by ``du`` (3,)."""

    def rescale(self, estimate: JacobianEstimate, k: float) -> JacobianEstimate:
        """After a zoom by k = f'/f (eq. 5)."""

    def reprobes(self) -> int:
        """How many times a trial may learn J afresh when progress stalls."""
