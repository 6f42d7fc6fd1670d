"""The servo: a look-and-move executor running a pluggable controller.

- ``protocol``: looks, actions, and the Controller and JacobianEstimator protocols;
- ``executor``: the look-and-move executor and its Memory;
- ``uncalibrated``: the paper's controller; ``calibrated``: the triangulating
  baseline; ``ibvs``: image-based visual servoing on the same calibration;
  ``gaze``: the pan-tilt control that search and fixation share;
- ``estimators``: Broyden, RLS with forgetting, Kalman on vec(J), re-probe only.
"""

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.calibrated import CalibratedController
from activeeye_drake.servo.estimators import ESTIMATOR_NAMES, make_estimator
from activeeye_drake.servo.executor import LookAndMoveExecutor, Memory, new_memory
from activeeye_drake.servo.ibvs import IbvsController
from activeeye_drake.servo.protocol import (CAMERAS, CONTACT, DONE, FAILED, ILL_CONDITIONED,
                                            JOINT_LIMIT, LENS_SHORT, LOST_TRACK, NO_FRAMES,
                                            NO_PROGRESS, NON_FINITE, OUT_OF_REACH, OUT_OF_VIEW,
                                            REFERENCE_OUT_OF_VIEW,
                                            TIMEOUT, Controller, Look)
from activeeye_drake.servo.uncalibrated import UncalibratedController


def make_controller(config: ServoConfig, initial_focal_mm: float,
                    widest_focal_mm: float | None = None,
                    image_size_px: tuple[int, int] = (640, 480)) -> Controller:
    """The controller ``config.controller`` names, with its estimator.
    ``widest_focal_mm``: the lens's shortest focal length (its specification),
    for the wide search (default: no wider than the start)."""
    if config.controller == "calibrated":
        return CalibratedController(config, initial_focal_mm)
    if config.controller == "ibvs":
        return IbvsController(config, initial_focal_mm)
    return UncalibratedController(config, make_estimator(config.estimator), initial_focal_mm,
                                  widest_focal_mm, image_size_px)


__all__ = ["CAMERAS", "CONTACT", "DONE", "ESTIMATOR_NAMES", "FAILED", "ILL_CONDITIONED",
           "JOINT_LIMIT", "LENS_SHORT", "LOST_TRACK", "NO_FRAMES", "NO_PROGRESS", "NON_FINITE",
           "OUT_OF_REACH", "OUT_OF_VIEW", "REFERENCE_OUT_OF_VIEW", "TIMEOUT",
           "CalibratedController", "Controller", "IbvsController", "Look", "LookAndMoveExecutor", "Memory",
           "UncalibratedController", "make_controller", "make_estimator", "new_memory"]
