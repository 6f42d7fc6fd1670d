"""Image-based visual servoing (IBVS), the field's standard calibrated law,
beside the paper's method: the servo closes its loop in both images.

The protocol is the calibrated baseline's (``servo.calibrated``): each
camera's projection matrix is fitted once from the reference corner's
images at known robot positions (again after a zoom only in the
``as_calibrated`` and ``after_fixation`` conditions). The servo then drives
the reference corner's images in both cameras onto the target corner's,
shifted by the approach offset:

    s = (u_l, v_l, u_r, v_r) of the reference corner,
    s* = target corner's images + L_T @ offset,
    dF = -gain * pinv(L) @ (s - s*),

with ``L`` (4 x 3, px per m) the interaction matrix of a point that moves
with the arm before the two static cameras, taken from the calibration at
the reference corner's triangulated position (its depth from the
calibrated triangulation). With the error measured in the images, a wrong
focal length or depth changes the rate, not the end point, unlike
triangulation. Converged below ``servo.converged_px``, visual feedback off,
one last move ``-pinv(L) (s - s_T)`` removes the offset, as the other
methods do.
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np

from activeeye_drake.scenario import register_control_law
from activeeye_drake.servo.calibrated import CHANGE_AT_M, CalibratedController, CalibratedLaw
from activeeye_drake.servo.protocol import (CAMERAS, FINAL_STAGE, NO_PROGRESS, PURSUIT_STAGE,
                                            Action, Fail, LookAgain, MoveArm)
from activeeye_drake.servo_math import capped_step, smoothed_image_rates, stalled, triangulate


# The weight of the newest look in the target's smoothed velocity.
FEED_FORWARD_SMOOTHING = 0.5


def point_image_jacobian(P: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """d(u, v)/d(p_W) (2 x 3, px per m) of the image ``(u, v) = (x0/x2, x1/x2)``,
    ``x = P [p_W; 1]``, of a world point moving before a camera with
    projection matrix ``P`` (3 x 4): the translational interaction matrix of
    a point, in pixels and world coordinates."""
    x = P @ np.append(np.asarray(p_W, float), 1.0)
    uv = x[:2] / x[2]
    return (P[:2, :3] - np.outer(uv, P[2, :3])) / x[2]


def stereo_interaction_matrix(projections: dict, p_W: np.ndarray) -> np.ndarray:
    """Both cameras' point Jacobians stacked, left over right (4 x 3)."""
    return np.vstack([point_image_jacobian(projections[c], p_W) for c in CAMERAS])


def ibvs_step(L: np.ndarray, error_px: np.ndarray, gain: float,
              max_step_m: float) -> np.ndarray:
    """The move ``-gain pinv(L) error`` (m), capped at ``max_step_m``."""
    return capped_step(-gain * np.linalg.pinv(L) @ np.asarray(error_px, float), max_step_m)


class IbvsController(CalibratedController):
    """IBVS in one of the baseline's conditions (``calibrated.CONDITIONS``),
    with the interaction matrix at the current features (ViSP's
    ``vpServo::CURRENT``); a subclass chooses another by overriding
    :meth:`interaction_matrix`. With the law's ``feed_forward`` a moving
    target's velocity, triangulated from look to look, is added to each step
    over the loop's period (the term ViSP's ``vpServo`` leaves to its user);
    with trial.pursuit_s it holds the target for that long once converged."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._stages[PURSUIT_STAGE] = self._servo3d
        # (A controller made without an Ibvs law has the baseline's: none.)
        self._feed_forward = getattr(self.law, "feed_forward", False)

    def target_motion(self, s) -> dict | None:
        """Each camera's target image rate, px/s, once measured: what look
        validation is told to expect (with feed_forward only)."""
        if not self._feed_forward or not s.target_uv_rate:
            return None
        return dict(s.target_uv_rate)

    def _measure_target(self, s, look, T: np.ndarray, situation) -> None:
        """The target's velocity (world, triangulated) and image rates since
        the last servo look, smoothed (the head held still since)."""
        dt = look.time_s - s.last_look_s
        if s.last_T is not None and dt > 0:
            s.cycle_s = dt
            a = FEED_FORWARD_SMOOTHING
            v = (T - s.last_T) / dt
            s.v_T = v if s.v_T is None else (1 - a) * s.v_T + a * v
            s.target_uv_rate = smoothed_image_rates(s.target_uv_rate, s.last_target_uv,
                                                    look.target_uv, dt, a)
        s.last_T, s.last_look_s = T, look.time_s
        s.last_target_uv = {c: np.asarray(look.target_uv[c], float) for c in CAMERAS}

    def _lead_m(self, s) -> np.ndarray:
        """The target's predicted move over the loop's period, m (zero
        without feed_forward, or before it is measured)."""
        if not self._feed_forward or s.v_T is None or not np.isfinite(s.cycle_s):
            return np.zeros(3)
        return s.v_T * s.cycle_s

    def interaction_matrix(self, projections: dict, p_current_W: np.ndarray,
                           p_desired_W: np.ndarray) -> np.ndarray:
        """The 4 x 3 matrix (px per m) a step is taken with, given the
        reference corner's triangulated position and where the servo wants
        it, m: here at the current one."""
        return stereo_interaction_matrix(projections, p_current_W)

    def _servo3d(self, s, look, situation) -> Action:
        if any(look.reference_uv.get(c) is None or look.target_uv.get(c) is None
               for c in CAMERAS):
            return LookAgain(s.stage, unusable="a corner is not seen")
        P = s.projection
        target = np.concatenate([np.asarray(look.target_uv[c], float) for c in CAMERAS])
        reference = np.concatenate([np.asarray(look.reference_uv[c], float) for c in CAMERAS])
        T = triangulate(P["left_camera"], P["right_camera"], target[:2], target[2:])
        F = triangulate(P["left_camera"], P["right_camera"], reference[:2], reference[2:])
        offset = np.array([0.0, 0.0, self.c.approach_offset_m])
        if not s.changed and float(np.abs(T + offset - F).max()) < CHANGE_AT_M:
            # Close: what the head does now (zoom, fixate) per the condition.
            s.changed, s.queue, s.errors_px = True, self.changes(), []
            return self._next(s, look, situation)
        goal = target + stereo_interaction_matrix(P, T) @ offset
        L = self.interaction_matrix(P, F, T + offset)
        error = reference - goal
        size = float(np.abs(error).max())
        s.errors_px.append(size)
        pursuing = s.stage == PURSUIT_STAGE
        if not pursuing and stalled(s.errors_px, self.c.no_progress_steps):
            return Fail(NO_PROGRESS)
        s.iterations += 1
        self._measure_target(s, look, T, situation)
        held = situation.time_s - s.pursuit_started_s >= situation.pursuit_s
        if s.changed and size < self.c.converged_px and situation.pursuit_s > 0 and not held:
            if not np.isfinite(s.pursuit_started_s):
                s.pursuit_started_s = situation.time_s
            s.stage, pursuing = PURSUIT_STAGE, True
        lead = self._lead_m(s)
        if (s.changed and size < self.c.converged_px and not pursuing) or (pursuing and held):
            s.stage = FINAL_STAGE
            L = self.interaction_matrix(P, F, T)
            return MoveArm(FINAL_STAGE, -np.linalg.pinv(L) @ (reference - target) + lead)
        return MoveArm(s.stage, capped_step(ibvs_step(L, error, self.c.gain, np.inf) + lead,
                                            self.c.max_step_m))


@register_control_law
@dc.dataclass
class Ibvs(CalibratedLaw):
    """IBVS on the baseline's calibration, in one of its conditions (YAML:
    ``!Ibvs {condition: after_fixation}``; see ``servo.calibrated``)."""

    # Add the target's motion, triangulated from look to look, to each step
    # over the loop's period (a calibrated baseline for a moving target;
    # named ibvs+feed_forward:<condition>).
    feed_forward: bool = False

    family: typing.ClassVar[str] = "ibvs"
    controller_class: typing.ClassVar[type] = IbvsController
    pursues: typing.ClassVar[bool] = True

    def method_name(self) -> str:
        return (f"{self.family}+feed_forward:{self.condition}" if self.feed_forward
                else super().method_name())
    description: typing.ClassVar[str] = (
        "`ibvs`, image-based visual servoing on the same calibration: it drives both "
        "cameras' images of the reference corner onto the target corner's (shifted by the "
        "approach offset) with `dF = -lambda L+ (s - s*)`, `L` the corner's 4 x 3 interaction "
        "matrix from the projection matrices at its triangulated position.")
