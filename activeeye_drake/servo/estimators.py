"""The built-in Jacobian estimators: each one YAML config, registered under
its class name as tag, that is its own estimator (it keeps nothing but its
immutable estimates), its maths in ``servo_math``.

Every one starts from the probes' least-squares J and rescales by k after a
zoom (eq. 5); they differ in how the servo's own steps refine it. A user's
estimator is registered the same way from a plugin (README: adding an
estimator).
"""

from __future__ import annotations

import dataclasses as dc
import functools
import inspect

import numpy as np

from activeeye_drake.field_checks import at_least, integer_at_least, positive, within
from activeeye_drake.registry import JacobianEstimatorConfig, register_jacobian_estimator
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


class _ItsOwnEstimator:
    """A config that is its own estimator (its methods read its fields)."""

    def make_estimator(self):
        return self


@register_jacobian_estimator(default=True)
@dc.dataclass
class Broyden(_ItsOwnEstimator, JacobianEstimatorConfig):
    """Broyden's rank-one update, guarded (the project's original estimator):
    steps shorter than ``min_step_m`` are not learned from (their image change
    is mostly tracking noise), nor corrections larger than
    ``max_relative_change`` of |J| (an outlier, or a model that no longer
    holds: the servo re-probes when it stops making progress)."""

    description = "Broyden's rank-one update of J after each step, guarded."

    min_step_m: float = at_least(0.0015, 0, "must be >= 0")
    max_relative_change: float = positive(0.3, "must be > 0")

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        J, accepted = broyden_update(estimate.J, dF, du, self.min_step_m,
                                     self.max_relative_change)
        return _estimate(J) if accepted else estimate

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k))

    def reprobes(self) -> int:
        return 1


@register_jacobian_estimator
@dc.dataclass
class Rls(_ItsOwnEstimator, JacobianEstimatorConfig):
    """Recursive least squares with exponential forgetting: every row of J
    shares the regressor (the move), so one 3 x 3 covariance serves all rows;
    older steps weigh ``forgetting`` times less per step. Steps shorter than
    ``min_step_m`` are not learned from. The probes start it with their own
    information, so its first J is theirs."""

    description = "Recursive least squares with exponential forgetting."

    forgetting: float = within(0.9, 0, 1, open_low=True)
    min_step_m: float = at_least(0.0015, 0, "must be >= 0")

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF), np.linalg.inv(probe_information(dF)))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        if float(np.linalg.norm(dF)) < self.min_step_m:
            return estimate
        return _estimate(*rls_update(estimate.J, estimate.P, dF, du, self.forgetting))

    def rescale(self, estimate, k) -> JacobianEstimate:
        # P lives in the moves' space (m), which a zoom does not change.
        return _estimate(rescale_for_zoom(estimate.J, k), estimate.P)

    def reprobes(self) -> int:
        return 1


@register_jacobian_estimator
@dc.dataclass
class Kalman(_ItsOwnEstimator, JacobianEstimatorConfig):
    """A Kalman filter on vec(J) (9 states): J drifts as a random walk whose
    standard deviation per step is ``process_noise_fraction`` of |J|, and
    each step's image change is measured with ``measurement_noise_px``
    standard deviation per component (the tracker's noise, through the
    difference of two looks)."""

    description = "A Kalman filter on vec(J), J a random walk."

    process_noise_fraction: float = positive(0.02, "must be > 0")
    measurement_noise_px: float = positive(0.15, "must be > 0")

    def initialise(self, du, dF) -> JacobianEstimate:
        r = self.measurement_noise_px ** 2
        return _estimate(jacobian_from_probes(du, dF), kalman_initial_covariance(dF, r))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        # The random walk's size per step is a fraction of |J| per entry.
        q = (self.process_noise_fraction * np.linalg.norm(estimate.J) / 3.0) ** 2
        return _estimate(*kalman_update(estimate.J, estimate.P, dF, du, q,
                                        self.measurement_noise_px ** 2))

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k), k * k * estimate.P)

    def reprobes(self) -> int:
        return 1


@register_jacobian_estimator
@dc.dataclass
class ReprobeOnly(_ItsOwnEstimator, JacobianEstimatorConfig):
    """No online update: J is the probes' and is learned afresh (three probing
    moves) whenever the servo stops making progress, up to ``max_reprobes``
    times in a trial."""

    description = "No online update: J learned afresh from probes when progress stalls."

    max_reprobes: int = integer_at_least(3, 0)

    def initialise(self, du, dF) -> JacobianEstimate:
        return _estimate(jacobian_from_probes(du, dF))

    def update(self, estimate, dF, du) -> JacobianEstimate:
        return estimate

    def rescale(self, estimate, k) -> JacobianEstimate:
        return _estimate(rescale_for_zoom(estimate.J, k))

    def reprobes(self) -> int:
        return self.max_reprobes


@register_jacobian_estimator
@dc.dataclass
class Robust(_ItsOwnEstimator, JacobianEstimatorConfig):
    """An M-estimator over a window of steps: J fitted by iteratively
    reweighted least squares with Huber's weights to the last ``window``
    steps (the probes first among them), so that one step whose look carried
    an outlier counts only in proportion to ``huber_px`` over its residual
    (px) instead of in full; held towards the previous J where the window's
    steps do not reach. Steps shorter than ``min_step_m`` are not learned
    from."""

    description = "Huber's M-estimator over a window of steps, refitted by IRLS."

    window: int = integer_at_least(8, 3)
    huber_px: float = positive(0.5, "must be > 0")
    min_step_m: float = at_least(0.0015, 0, "must be >= 0")

    def initialise(self, du, dF) -> JacobianEstimate:
        du, dF = np.atleast_2d(du), np.atleast_2d(dF)
        steps = tuple((frozen_array(dF[:, i]), frozen_array(du[:, i]))
                      for i in range(dF.shape[1]))
        return JacobianEstimate(J=frozen_array(jacobian_from_probes(du, dF)), steps=steps)

    def update(self, estimate, dF, du) -> JacobianEstimate:
        if float(np.linalg.norm(dF)) < self.min_step_m:
            return estimate
        steps = (estimate.steps + ((frozen_array(np.array(dF, float)),
                                    frozen_array(np.array(du, float))),))[-self.window:]
        J = huber_jacobian(np.column_stack([s[0] for s in steps]),
                           np.column_stack([s[1] for s in steps]), self.huber_px,
                           J_prior=estimate.J)
        return JacobianEstimate(J=frozen_array(J), steps=steps)

    def rescale(self, estimate, k) -> JacobianEstimate:
        # Image changes scale by k with the zoom; the moves do not.
        steps = tuple((dF, frozen_array(k * np.asarray(du))) for dF, du in estimate.steps)
        return JacobianEstimate(J=frozen_array(rescale_for_zoom(estimate.J, k)), steps=steps)

    def reprobes(self) -> int:
        return 1


@register_jacobian_estimator
@dc.dataclass
class DynamicBroyden(_ItsOwnEstimator, JacobianEstimatorConfig):
    """Broyden's update for a moving target (Piepmeier, McMurray and Lipkin,
    "Uncalibrated dynamic visual servoing", 2004): each step's image change
    less the part the target's own image motion made between its two looks
    (``-(du/dt) dt``, measured from the target corner's terms of the
    pseudo-image, ``servo_math.target_pseudo_image``), so that J is not
    bent by the target's motion; and that motion's rate, smoothed
    exponentially (``rate_smoothing``: the weight of the newest step), which
    the law's step and final move carry over the loop's period (the
    Gauss-Newton step with prediction). The probes' J is corrected the same
    way. Guarded as Broyden is; a still target gives a rate near zero."""

    description = ("Broyden's update less the target's own motion, with that motion's "
                   "rate predicted (Piepmeier et al. 2004).")

    min_step_m: float = at_least(0.0015, 0, "must be >= 0")
    max_relative_change: float = positive(0.3, "must be > 0")
    rate_smoothing: float = within(0.5, 0, 1, open_low=True)

    def initialise(self, du, dF, step=None) -> JacobianEstimate:
        du = np.atleast_2d(np.asarray(du, float))
        target_du = getattr(step, "target_du", None)
        if target_du is None:
            return dc.replace(_estimate(jacobian_from_probes(du, dF)), du_dt=frozen_array(
                np.zeros(du.shape[0])))
        target_du = np.atleast_2d(np.asarray(target_du, float))
        rate = target_du.sum(axis=1) / float(np.sum(step.dt_s))
        return dc.replace(_estimate(jacobian_from_probes(du - target_du, dF)),
                          du_dt=frozen_array(rate))

    def update(self, estimate, dF, du, step=None) -> JacobianEstimate:
        target_du = getattr(step, "target_du", None)
        rate = estimate.du_dt if estimate.du_dt is not None else np.zeros(len(du))
        if target_du is None or not np.isfinite(step.dt_s) or step.dt_s <= 0:
            # The target missed in a camera: its motion is taken as predicted.
            target_du = np.asarray(rate) * (step.dt_s if step is not None
                                            and np.isfinite(step.dt_s) else 0.0)
        else:
            a = self.rate_smoothing
            rate = (1.0 - a) * np.asarray(rate) + a * np.asarray(target_du) / step.dt_s
        J, _ = broyden_update(estimate.J, dF, du, self.min_step_m, self.max_relative_change,
                              target_du=target_du)
        return dc.replace(_estimate(J), du_dt=frozen_array(np.array(rate, float)))

    def rescale(self, estimate, k) -> JacobianEstimate:
        # Image changes, the target's too, scale by k with the zoom.
        rate = None if estimate.du_dt is None else frozen_array(k * np.asarray(estimate.du_dt))
        return dc.replace(_estimate(rescale_for_zoom(estimate.J, k)), du_dt=rate)

    def reprobes(self) -> int:
        return 1


def make_estimator(config: JacobianEstimatorConfig) -> JacobianEstimator:
    """The estimator a ``servo.estimator`` config describes."""
    return config.make_estimator()


def _signature_has_step(method) -> bool:
    try:
        return "step" in inspect.signature(method).parameters
    except (TypeError, ValueError):
        return False


@functools.cache
def _takes_the_step(kind: type, name: str) -> bool:
    return _signature_has_step(getattr(kind, name))


def takes_the_step(method) -> bool:
    """Whether an estimator's method takes the learning step itself (a
    ``step`` keyword: its time, the arm's joints) beside its numbers; read
    once per estimator class and method."""
    owner = getattr(method, "__self__", None)
    if owner is None or not hasattr(type(owner), method.__name__):
        return _signature_has_step(method)
    return _takes_the_step(type(owner), method.__name__)


def learn(estimator: JacobianEstimator, estimate: JacobianEstimate | None,
          step: LearningStep) -> JacobianEstimate:
    """``estimate`` after one learning step (probes give J afresh; a servo
    step or a zoom needs an estimate to refine). A method of the estimator
    that declares a ``step`` keyword is given the step too (when it was
    learned, the arm's joint positions then)."""
    if isinstance(step, LearnFromProbes):
        method, args = estimator.initialise, (step.du, step.dF)
    elif estimate is None:
        raise ValueError(f"{type(step).__name__} before any estimate: J is learned from "
                         "probes first")
    elif isinstance(step, LearnFromStep):
        method, args = estimator.update, (estimate, step.dF, step.du)
    elif isinstance(step, RescaleForZoom):
        method, args = estimator.rescale, (estimate, step.k)
    else:
        raise TypeError(f"{step!r} is not a learning step")
    return method(*args, step=step) if takes_the_step(method) else method(*args)
