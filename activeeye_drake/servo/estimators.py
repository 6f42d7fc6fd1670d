"""The Jacobian estimators: thin classes over ``servo_math``'s updates.

Every one starts from the probes' least-squares J and rescales by k after a
zoom (eq. 5); they differ in how the servo's own steps refine it. Built from
their YAML configs (``scenario.Broyden`` and the rest) by :func:`make_estimator`.
"""

from __future__ import annotations

import numpy as np

from activeeye_drake.scenario import Broyden, Kalman, ReprobeOnly, Rls, Robust
from activeeye_drake.servo.protocol import (JacobianEstimate, JacobianEstimator,
                                            LearnFromProbes, LearnFromStep, LearningStep,
                                            RescaleForZoom)
from activeeye_drake.servo_math import (broyden_update, huber_jacobian, jacobian_from_probes,
                                        kalman_initial_covariance, kalman_update,
                                        probe_information, rescale_for_zoom, rls_update)
from activeeye_drake.values import frozen_array


def _estimate(J: np.ndarray, P: np.ndarray | None = None) -> JacobianEstimate:
    return JacobianEstimate(J=frozen_array(np.array(J, float)),
                            P=None if P is None else frozen_array(np.array(P, float)))


class BroydenEstimator:
    """Guarded Broyden rank-one updates (see ``scenario.Broyden``)."""

    name = "broyden"

    def __init__(self, config: Broyden):
        self.c = config

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        J, accepted = broyden_update(estimate.J, dF, du, self.c.min_step_m,
                                     self.c.max_relative_change)
        return _estimate(J) if accepted else estimate

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k))

    def reprobes(self) -> int:
        return 1


class RlsEstimator:
    """Recursive least squares with exponential forgetting (``scenario.Rls``).
    The probes start it with their own information, so its first J is theirs."""

    name = "rls"

    def __init__(self, config: Rls):
        self.c = config

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF), np.linalg.inv(probe_information(dF)))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        if float(np.linalg.norm(dF)) < self.c.min_step_m:
            return estimate
        return _estimate(*rls_update(estimate.J, estimate.P, dF, du, self.c.forgetting))

    def rescale(self, estimate, k) -> JacobianEstimate:
        # P lives in the moves' space (m), which a zoom does not change.
        return _estimate(rescale_for_zoom(estimate.J, k), estimate.P)

    def reprobes(self) -> int:
        return 1


class KalmanEstimator:
    """A Kalman filter on vec(J) (``scenario.Kalman``)."""

    name = "kalman"

    def __init__(self, config: Kalman):
        self.c = config

    def initialise(self, du, dF) -> JacobianEstimate:
        r = self.c.measurement_noise_px ** 2
        return _estimate(jacobian_from_probes(du, dF), kalman_initial_covariance(dF, r))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        # The random walk's size per step is a fraction of |J| per entry.
        q = (self.c.process_noise_fraction * np.linalg.norm(estimate.J) / 3.0) ** 2
        return _estimate(*kalman_update(estimate.J, estimate.P, dF, du, q,
                                        self.c.measurement_noise_px ** 2))

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k), k * k * estimate.P)

    def reprobes(self) -> int:
        return 1


class ReprobeOnlyEstimator:
    """No online update; J is learned afresh when progress stalls (``scenario.ReprobeOnly``)."""

    name = "reprobe_only"

    def __init__(self, config: ReprobeOnly):
        self.c = config

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        return estimate

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k))

    def reprobes(self) -> int:
        return self.c.max_reprobes


class RobustEstimator:
    """Huber's M-estimator over the last ``window`` steps, the probes first
    among them (``scenario.Robust``): J refitted by IRLS after every step,
    held towards the previous J where the window's steps do not reach."""

    name = "robust"

    def __init__(self, config: Robust):
        self.c = config

    def initialise(self, du, dF) -> JacobianEstimate:
        du, dF = np.atleast_2d(du), np.atleast_2d(dF)
        steps = tuple((frozen_array(dF[:, i]), frozen_array(du[:, i]))
                      for i in range(dF.shape[1]))
        return JacobianEstimate(J=frozen_array(jacobian_from_probes(du, dF)), steps=steps)

    def update(self, estimate, dF, du) -> JacobianEstimate:
        if float(np.linalg.norm(dF)) < self.c.min_step_m:
            return estimate
        steps = (estimate.steps + ((frozen_array(np.array(dF, float)),
                                    frozen_array(np.array(du, float))),))[-self.c.window:]
        J = huber_jacobian(np.column_stack([s[0] for s in steps]),
                           np.column_stack([s[1] for s in steps]), self.c.huber_px,
                           J_prior=estimate.J)
        return JacobianEstimate(J=frozen_array(J), steps=steps)

    def rescale(self, estimate, k) -> JacobianEstimate:
        # Image changes scale by k with the zoom; the moves do not.
        steps = tuple((dF, frozen_array(k * np.asarray(du))) for dF, du in estimate.steps)
        return JacobianEstimate(J=frozen_array(rescale_for_zoom(estimate.J, k)), steps=steps)

    def reprobes(self) -> int:
        return 1


_ESTIMATORS = {Broyden: BroydenEstimator, Rls: RlsEstimator, Kalman: KalmanEstimator,
               ReprobeOnly: ReprobeOnlyEstimator, Robust: RobustEstimator}


def make_estimator(config) -> JacobianEstimator:
    """The estimator a ``servo.estimator`` config describes."""
    return _ESTIMATORS[type(config)](config)


def learn(estimator: JacobianEstimator, estimate: JacobianEstimate | None,
          step: LearningStep) -> JacobianEstimate:
    """``estimate`` after one learning step (probes give J afresh; a servo
    step or a zoom needs an estimate to refine)."""
    if isinstance(step, LearnFromProbes):
        return estimator.initialise(step.du, step.dF)
    if estimate is None:
        raise ValueError(f"{type(step).__name__} before any estimate: J is learned from "
                         "probes first")
    if isinstance(step, LearnFromStep):
        return estimator.update(estimate, step.dF, step.du)
    if isinstance(step, RescaleForZoom):
        return estimator.rescale(estimate, step.k)
    raise TypeError(f"{step!r} is not a learning step")
