"""The calibrated baseline the paper argues against: each camera's projection
matrix is fitted once from the reference corner's images at known robot
positions, and the servo then trusts triangulation.

Stages: search -> calibrate -> servo3d (approach) -> [changes] -> refine3d -> final -> done,
where the changes, made once the corners are close, depend on the condition:

- ``as_calibrated``: zoom to the final focal length and calibrate again there;
- ``after_zoom``: zoom, keeping the initial focal length's calibration;
- ``after_fixation``: zoom and calibrate again (if it zooms), then fixate.
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np

from activeeye_drake.field_checks import one_of, positive
from activeeye_drake.scenario import ControlLaw, ServoConfig, register_control_law
from activeeye_drake.servo.gaze import GazeController, GazeState
from activeeye_drake.servo.protocol import (CAMERAS, FINAL_STAGE, NO_PROGRESS, Action,
                                            ControllerSummary, HeadFacts,
                                            Done, Fail, Look, LookAgain, MoveArm, Situation,
                                            Zoom, final_look_u)
from activeeye_drake.servo_math import capped_step, fit_projection_matrix, stalled, triangulate
from activeeye_drake.values import CopiesContainers

# The triangulated error below which the head makes its condition's changes, m.
CHANGE_AT_M = 0.005
# What the calibrated laws do after calibrating, in reading order (see above).
CONDITIONS = ("as_calibrated", "after_zoom", "after_fixation")


def calibration_box(d: float) -> list[np.ndarray]:
    """The calibration moves' corners relative to the start, m: a box from
    the start towards the head or away, to the right and up. The reference
    disk lies up and right of its corner, so these moves keep it clear of the
    target's image."""
    return [np.array([x, y, z]) for x in (-d / 2, d / 2) for y in (0.0, d) for z in (0.0, d)]


@dc.dataclass
class CalibratedState(CopiesContainers):
    stage: str = "search"
    gaze: GazeState = dc.field(default_factory=GazeState)
    calibration: list = dc.field(default_factory=list)   # (p_WE, {camera: uv})
    calibration_start_m: np.ndarray | None = None
    projection: dict = dc.field(default_factory=dict)    # camera -> 3 x 4
    changed: bool = False
    queue: list = dc.field(default_factory=list)         # the changes still to make
    zoom_requested: bool = False
    errors_m: list = dc.field(default_factory=list)
    errors_px: list = dc.field(default_factory=list)      # IBVS: the image error, px
    iterations: int = 0
    final_u: np.ndarray | None = None
    # A pursuit (IBVS's: trial.pursuit_s): when it began (nan: it has not);
    # the target corner, triangulated, and its image in each camera at the
    # last servo look, when that was, and what the target's motion is
    # measured to be from look to look (world m/s; each image, px/s).
    pursuit_started_s: float = float("nan")
    last_T: np.ndarray | None = None
    last_target_uv: dict = dc.field(default_factory=dict)
    last_look_s: float = float("nan")
    cycle_s: float = float("nan")
    v_T: np.ndarray | None = None
    target_uv_rate: dict = dc.field(default_factory=dict)


class CalibratedController:
    """The baseline in one of its conditions (one of CONDITIONS)."""

    def __init__(self, config: ServoConfig, condition: str, initial_focal_mm: float,
                 law: "CalibratedLaw | None" = None):
        """``law``: the law's own knobs (default: the defaults, in ``condition``)."""
        self.c = config
        self.law = law if law is not None else Calibrated(condition)
        self.condition = condition
        self.gaze = GazeController(config)
        self._zooms = config.final_focal_length_mm > initial_focal_mm
        self._stages = dict(search=self._gaze, fixate=self._gaze, calibrate=self._calibrate,
                            baseline_zoom=self._zoom, servo3d=self._servo3d,
                            refine3d=self._servo3d, final=self._final)

    def initial_state(self) -> CalibratedState:
        return CalibratedState()

    def act(self, s: CalibratedState, look: Look, situation: Situation) -> Action:
        return self._stages[s.stage](s, look, situation)

    def prediction(self, state) -> None:
        """No image-space model of a move to check looks against."""
        return None

    def summary(self, s: CalibratedState) -> ControllerSummary:
        return ControllerSummary(iterations=s.iterations, jacobian_condition=float("nan"),
                                 final_u=s.final_u, J=None, estimator="")

    def changes(self) -> list[str]:
        """The stages the condition makes once the corners are close, then
        the servo that ends the trial (``refine3d``: the head as it will stay,
        the calibration the last one)."""
        stages = ["baseline_zoom"] if self._zooms else []
        if self.condition in ("as_calibrated", "after_fixation") and self._zooms:
            stages.append("calibrate")
        if self.condition == "after_fixation":
            stages.append("fixate")
        return stages + ["refine3d"]

    def _next(self, s, look, situation) -> Action:
        s.stage = s.queue.pop(0) if s.queue else ("refine3d" if s.changed else "servo3d")
        s.gaze = GazeState()
        # The head or the lenses change here: the target's measured motion
        # starts again.
        s.last_T, s.last_target_uv, s.v_T, s.target_uv_rate = None, {}, None, {}
        if s.stage == "calibrate":
            s.calibration, s.calibration_start_m = [], None
        return self._stages[s.stage](s, look, situation)

    def _gaze(self, s, look, situation) -> Action:
        action = self.gaze.act(s.gaze, look, s.stage)
        if action is not None:
            return action
        if s.stage == "search":
            s.stage = "calibrate"
            return LookAgain("calibrate")
        return self._next(s, look, situation)

    def _calibrate(self, s, look, situation) -> Action:
        """Moves the reference corner through the corners of a box at known
        robot positions and fits each camera's projection matrix to its images."""
        if any(look.reference_uv.get(c) is None for c in CAMERAS):
            return LookAgain(s.stage, unusable="reference corner not seen while calibrating")
        command = np.array(situation.flange_command_m, float)
        if s.calibration_start_m is None:
            s.calibration_start_m = command
        s.calibration.append((command, {c: np.asarray(look.reference_uv[c]) for c in CAMERAS}))
        # The box shrinks as the lenses zoom, so that it stays in view.
        box = calibration_box(self.law.calibration_cube_m * situation.initial_focal_mm
                              / situation.focal_command_mm)
        if len(s.calibration) <= len(box):
            goal = s.calibration_start_m + box[len(s.calibration) - 1]
            return MoveArm(s.stage, goal - command)
        points = np.array([p for p, _ in s.calibration])
        s.projection = {c: fit_projection_matrix(points, np.array([uv[c] for _, uv in
                                                                   s.calibration]))
                        for c in CAMERAS}
        return self._next(s, look, situation)

    def _zoom(self, s, look, situation) -> Action:
        if not s.zoom_requested:
            s.zoom_requested = True
            return Zoom(s.stage, self.c.final_focal_length_mm)
        return self._next(s, look, situation)

    def _servo3d(self, s, look, situation) -> Action:
        """Servo on the triangulated 3D difference, trusting the calibration."""
        if any(look.reference_uv.get(c) is None or look.target_uv.get(c) is None
               for c in CAMERAS):
            return LookAgain(s.stage, unusable="a corner is not seen")
        P_l, P_r = s.projection["left_camera"], s.projection["right_camera"]
        T = triangulate(P_l, P_r, look.target_uv["left_camera"], look.target_uv["right_camera"])
        F = triangulate(P_l, P_r, look.reference_uv["left_camera"],
                        look.reference_uv["right_camera"])
        # Approach the point the offset above the target (F = T + offset), as
        # the uncalibrated controller does, so neither disk hides the other.
        error = (T - F) + np.array([0.0, 0.0, self.c.approach_offset_m])
        size = float(np.abs(error).max())
        s.errors_m.append(size)
        if stalled(s.errors_m, self.c.no_progress_steps):
            return Fail(NO_PROGRESS)
        if size < CHANGE_AT_M and not s.changed:
            # Close: what the head does now (zoom, fixate) per the condition.
            s.changed, s.queue, s.errors_m = True, self.changes(), []
            return self._next(s, look, situation)
        s.iterations += 1
        if size < self.law.converged_m and s.changed:
            s.stage = FINAL_STAGE
            return MoveArm(FINAL_STAGE, T - F)
        return MoveArm(s.stage, capped_step(self.c.gain * error, self.c.max_step_m))

    def _final(self, s, look, situation) -> Action:
        s.final_u = final_look_u(look)
        return Done()


@dc.dataclass
class CalibratedLaw(ControlLaw):
    """A law calibrated once, in one of CONDITIONS (named ``<family>:<condition>``)."""

    condition: str = one_of("as_calibrated", CONDITIONS)
    # The calibration moves: the corners of a cube this wide, m (shrunk as
    # the lenses zoom, so it stays in view).
    calibration_cube_m: float = positive(0.03)
    # Converged below this triangulated error, m (about what the rsd
    # method's 0.3 px means at 25 mm: triangulation noise is larger than a
    # tighter threshold). IBVS converges in the images (servo.converged_px).
    converged_m: float = positive(0.0003)
    family: typing.ClassVar[str] = "calibrated"
    controller_class: typing.ClassVar[type] = CalibratedController
    # It zooms in every condition; its fixation is a condition
    # (after_fixation), not servo.fixate.
    zooms: typing.ClassVar[bool] = True
    variants_note: typing.ClassVar[str] = (
        "Conditions of the calibrated laws (`<law>:<condition>`): `as_calibrated` "
        "(calibrated again after zooming), `after_zoom` (calibrated at the initial focal "
        "length, then zoomed), `after_fixation` (calibrated, then the cameras turn to "
        "fixate).")

    def method_name(self) -> str:
        return f"{self.family}:{self.condition}"

    @property
    def calibrated_before_zoom(self) -> bool:
        return self.condition == "after_zoom"

    @classmethod
    def variants(cls) -> list["CalibratedLaw"]:
        return [cls(condition) for condition in CONDITIONS]

    def make_controller(self, servo: ServoConfig, head: HeadFacts) -> CalibratedController:
        return self.controller_class(servo, self.condition, head.initial_focal_mm, law=self)


@register_control_law
@dc.dataclass
class Calibrated(CalibratedLaw):
    """The triangulating baseline in a condition (YAML: ``!Calibrated
    {condition: after_zoom}``): ``as_calibrated`` (calibrated again after
    zooming), ``after_zoom`` (the initial focal length's calibration kept) or
    ``after_fixation`` (calibrated again, then fixating)."""

    description: typing.ClassVar[str] = (
        "`calibrated`, the baseline the paper argues against: each camera calibrated once "
        "with a projection matrix fitted to the reference corner's images at known arm "
        "positions; it triangulates both corners (`cv2.triangulatePoints`) and servos on "
        "their 3D difference.")
