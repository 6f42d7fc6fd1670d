"""IBVS with the interaction matrix averaged over the current and the
desired features: a control law of one's own, outside the package.

    activeeye trial --plugin examples/ibvs_mean.py \
        --scenario_text '{servo: {controller: !IbvsMean {condition: as_calibrated}}}'

The project's ``!Ibvs`` takes its interaction matrix ``L`` at the current
features (the reference corner where the calibration triangulates it now;
ViSP's ``vpServo::CURRENT``). Taking it at the desired features alone
(``DESIRED``) makes the law's Jacobian constant but wrong far from the goal;
the mean of the two, ``L = (L(s) + L(s*)) / 2`` (ViSP's ``vpServo::MEAN``;
Malis, "Improving vision-based control using efficient second-order
minimization techniques", ICRA 2004), is a second-order approximation of
the error's dynamics between them, and its trajectories are straighter.

Everything else is IBVS's: the same calibration once at the initial focal
length (and again after a zoom in the ``as_calibrated`` and
``after_fixation`` conditions), the same approach offset, the same one-shot
final move. The tag ``!IbvsMean`` takes the same ``condition`` choices.
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np

from activeeye_drake.scenario import register_control_law
from activeeye_drake.servo.calibrated import CalibratedLaw
from activeeye_drake.servo.ibvs import IbvsController, stereo_interaction_matrix


def mean_interaction_matrix(projections: dict, p_current_W: np.ndarray,
                            p_desired_W: np.ndarray) -> np.ndarray:
    """``(L(s) + L(s*)) / 2``: both cameras' point Jacobians (4 x 3, px per
    m) at the current and at the desired position of the point, averaged."""
    return 0.5 * (stereo_interaction_matrix(projections, p_current_W)
                  + stereo_interaction_matrix(projections, p_desired_W))


class IbvsMeanController(IbvsController):
    """IBVS whose steps use the mean interaction matrix."""

    def interaction_matrix(self, projections: dict, p_current_W: np.ndarray,
                           p_desired_W: np.ndarray) -> np.ndarray:
        return mean_interaction_matrix(projections, p_current_W, p_desired_W)


@register_control_law
@dc.dataclass
class IbvsMean(CalibratedLaw):
    """IBVS with the mean interaction matrix, in one of the calibrated
    baseline's conditions (YAML: ``!IbvsMean {condition: after_zoom}``)."""

    family: typing.ClassVar[str] = "ibvs_mean"
    controller_class: typing.ClassVar[type] = IbvsMeanController
    description: typing.ClassVar[str] = (
        "`ibvs_mean`, IBVS with the interaction matrix averaged over the current and the "
        "desired features, `L = (L(s) + L(s*)) / 2` (ViSP's `vpServo::MEAN`; Malis, 2004), "
        "on the calibrated laws' calibration.")
