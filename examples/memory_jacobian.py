"""A memory-based Jacobian: J fitted by local least squares to the stored
(move, image change) pairs nearest in joint space, a Jacobian estimator of
one's own, outside the package.

    activeeye trial --plugin examples/memory_jacobian.py \
        --scenario_text '{servo: {estimator: !MemoryJacobian {neighbours: 8}}}'

Farahmand, Shademan and Jagersand ("Global visual-motor estimation for
uncalibrated visual servoing", IROS 2007) keep every (joint configuration,
move, feature change) the robot has seen and, at the configuration it is in,
fit J to the K samples nearest to it in joint space, instead of refining one
J step by step as Broyden's update does: what the memory learned in one part
of the workspace is not forgotten while the arm is elsewhere, and a J is
local to where it is used. Here the moves are the reference corner's (m, in
the robot's frame, as every estimator of the project learns them) and the
features the pseudo-image (px); each learning step is stamped with the arm's
joint positions as its encoders read them (``step.q_rad``), the probes'
three moves with the configuration they ended at.

Knobs: ``neighbours`` (K), ``memory_size`` (the pairs kept, oldest dropped
first), ``min_step_m`` (shorter moves are mostly tracking noise and are not
stored) and ``prior_weight`` (where the K moves do not span the three
directions, J is held towards the previous estimate with this weight of the
moves' mean information). A zoom by k rescales the stored image changes by
k, as it rescales J (eq. 5).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.plugins import (JacobianEstimate, JacobianEstimatorConfig, at_least,
                                     integer_at_least, register_jacobian_estimator)


@dc.dataclass(frozen=True)
class Sample:
    """One stored pair: the joint positions it was learned at (rad; None
    where unknown), the reference corner's move (3,) m and the pseudo-image's
    change (3,) px."""

    q_rad: np.ndarray | None
    dF: np.ndarray
    du: np.ndarray


def nearest(samples: tuple, q_rad: np.ndarray | None, count: int) -> list[Sample]:
    """The ``count`` samples nearest to ``q_rad`` in joint space (Euclidean,
    rad), the newest first among equals; the newest ``count`` where the
    configuration is unknown."""
    order = list(range(len(samples)))[::-1]            # newest first
    if q_rad is not None and all(s.q_rad is not None for s in samples):
        q = np.asarray(q_rad, float)
        distance = {i: float(np.linalg.norm(np.asarray(samples[i].q_rad) - q)) for i in order}
        order.sort(key=lambda i: distance[i])          # stable: ties keep the newest first
    return [samples[i] for i in order[:count]]


def local_jacobian(samples: list[Sample], J_prior: np.ndarray | None,
                   prior_weight: float) -> np.ndarray:
    """J of ``du = -J dF`` by least squares over ``samples``, with a ridge
    towards ``J_prior`` of ``prior_weight`` times the moves' mean
    information per direction (none without a prior)."""
    S = -np.column_stack([s.dF for s in samples])      # 3 x n, m
    U = np.column_stack([s.du for s in samples])       # 3 x n, px
    information = S @ S.T
    if J_prior is None:
        return U @ np.linalg.pinv(S)
    ridge = prior_weight * float(np.trace(information)) / 3.0
    # Each row of J: (S S' + r I) j = S u + r j_prior.
    return np.linalg.solve(information + ridge * np.eye(3),
                           S @ U.T + ridge * np.asarray(J_prior, float).T).T


class MemoryJacobianEstimator:
    """The estimator a ``!MemoryJacobian`` config describes; its memory
    travels in each estimate (``JacobianEstimate.extra``), never in place."""

    def __init__(self, config: "MemoryJacobian"):
        self.c = config

    def _estimate(self, samples: tuple, J: np.ndarray) -> JacobianEstimate:
        J = np.array(J, float)
        J.flags.writeable = False
        return JacobianEstimate(J=J, extra=samples[-self.c.memory_size:])

    def initialise(self, du, dF, step=None) -> JacobianEstimate:
        du, dF = np.atleast_2d(du), np.atleast_2d(dF)
        q = None if step is None else step.q_rad
        samples = tuple(Sample(q, _frozen(dF[:, i]), _frozen(du[:, i]))
                        for i in range(dF.shape[1]))
        return self._estimate(samples, local_jacobian(list(samples), None, 0.0))

    def update(self, estimate, dF, du, step=None) -> JacobianEstimate:
        if float(np.linalg.norm(dF)) < self.c.min_step_m:
            return estimate
        q = None if step is None else step.q_rad
        samples = (estimate.extra + (Sample(q, _frozen(dF), _frozen(du)),))
        samples = samples[-self.c.memory_size:]
        near = nearest(samples, q, self.c.neighbours)
        return self._estimate(samples, local_jacobian(near, estimate.J, self.c.prior_weight))

    def rescale(self, estimate, k, step=None) -> JacobianEstimate:
        samples = tuple(dc.replace(s, du=_frozen(k * np.asarray(s.du))) for s in estimate.extra)
        return self._estimate(samples, k * np.asarray(estimate.J))

    def reprobes(self) -> int:
        return 1


def _frozen(array) -> np.ndarray:
    array = np.array(array, float)
    array.flags.writeable = False
    return array


@register_jacobian_estimator
@dc.dataclass
class MemoryJacobian(JacobianEstimatorConfig):
    """A memory-based Jacobian (Farahmand, Shademan and Jagersand, IROS
    2007): J fitted to the ``neighbours`` stored steps nearest in joint space
    (YAML: ``!MemoryJacobian {neighbours: 8, memory_size: 60}``)."""

    description = ("A memory of (joints, move, image change) samples; J fitted by local least "
                   "squares to the K nearest in joint space (Farahmand, Shademan and "
                   "Jagersand, IROS 2007).")

    neighbours: int = integer_at_least(6, 3)
    memory_size: int = integer_at_least(60, 3)
    min_step_m: float = at_least(0.0015, 0, "must be >= 0")
    prior_weight: float = at_least(0.01, 0, "must be >= 0")

    def make_estimator(self) -> MemoryJacobianEstimator:
        return MemoryJacobianEstimator(self)
