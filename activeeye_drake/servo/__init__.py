"""The servo: a look-and-move executor running a pluggable control law.

- ``protocol``: looks, actions, and the Controller and JacobianEstimator protocols;
- ``executor``: the look-and-move executor and its Memory;
- one module per control law, each its YAML config (registered as a tag of
  ``servo.controller``) and its Controller: ``uncalibrated`` (the paper's),
  ``calibrated`` (the triangulating baseline), ``ibvs`` (image-based visual
  servoing on the same calibration);
- ``gaze``: the pan-tilt control that search and fixation share;
- ``estimators``: Broyden, RLS with forgetting, Kalman on vec(J), re-probe
  only, a robust M-estimator.
"""

import importlib
import pkgutil

from activeeye_drake.scenario import ServoConfig
# The paper's law first: importing a law's module registers it.
from activeeye_drake.servo.uncalibrated import Uncalibrated, UncalibratedController
from activeeye_drake.servo.calibrated import Calibrated, CalibratedController  # noqa: I001
from activeeye_drake.servo.ibvs import Ibvs, IbvsController
from activeeye_drake.servo.estimators import make_estimator
from activeeye_drake.servo.executor import LookAndMoveExecutor, Memory, new_memory
from activeeye_drake.servo.protocol import (CAMERAS, CONTACT, DONE, FAILED, ILL_CONDITIONED,
                                            JOINT_LIMIT, LENS_SHORT, LOST_TRACK, NO_FRAMES,
                                            NO_PROGRESS, NON_FINITE, OUT_OF_REACH, OUT_OF_VIEW,
                                            REFERENCE_OUT_OF_VIEW, TIMEOUT, Controller,
                                            HeadFacts, Look)


# A law in a module of its own anywhere in this package is registered too:
# adding one touches its module (and its tests and scenarios) alone.
for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")


def make_controller(config: ServoConfig, initial_focal_mm: float,
                    widest_focal_mm: float | None = None,
                    image_size_px: tuple[int, int] = (640, 480),
                    estimator=None) -> Controller:
    """The Controller of ``config.controller``'s law. ``widest_focal_mm``:
    the lens's shortest focal length (its specification), for the wide
    search (default: no wider than the start); ``estimator``: the trial's
    Jacobian estimator (default: one made from ``config.estimator``)."""
    head = HeadFacts(initial_focal_mm=initial_focal_mm,
                     widest_focal_mm=(initial_focal_mm if widest_focal_mm is None
                                      else widest_focal_mm),
                     image_size_px=tuple(image_size_px),
                     estimator=estimator)
    return config.controller.make_controller(config, head)


__all__ = ["CAMERAS", "CONTACT", "DONE", "FAILED", "ILL_CONDITIONED",
           "JOINT_LIMIT", "LENS_SHORT", "LOST_TRACK", "NO_FRAMES", "NO_PROGRESS", "NON_FINITE",
           "OUT_OF_REACH", "OUT_OF_VIEW", "REFERENCE_OUT_OF_VIEW", "TIMEOUT", "Calibrated",
           "CalibratedController", "Controller", "HeadFacts", "Ibvs", "IbvsController", "Look",
           "LookAndMoveExecutor", "Memory", "Uncalibrated", "UncalibratedController",
           "make_controller", "make_estimator", "new_memory"]
