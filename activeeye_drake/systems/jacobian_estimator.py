"""The Jacobian estimator as a block of the trial Diagram."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from activeeye_drake.servo.estimators import learn
from activeeye_drake.servo.protocol import JacobianEstimator, JacobianModel, LearningRequest
from activeeye_drake.servo_math import condition_number
from activeeye_drake.values import frozen_array

# The covariance port's value where the estimator carries none.
_NONE = frozen_array(np.zeros(0))


class JacobianEstimatorSystem(LeafSystem):
    """Learns J of ``u = J (T - F)`` from what the servo sends it.

    Input ``learning`` (LearningRequest): the servo's latest learning step
    (the probes, a servo step, a zoom's k), numbered. State: the JacobianModel
    (the estimate, and the number of the step it has learned). Outputs
    ``model`` (JacobianModel), ``J`` (9, row-major, px/m; NaN before the
    first estimate), ``condition_number`` (1) and ``covariance`` (abstract: the
    estimator's P as it carries it, of any size; an empty array where it
    carries none).

    The estimate is advanced by a periodic unrestricted update every
    ``period_s`` (the supervisor's tick), half a period after the
    supervisor's own: a request the supervisor makes at one tick is learned
    between ticks and read at the next, so nothing loops algebraically and
    one learning step costs the servo one tick of simulated time (20 ms at
    ``servo.tick_s`` 0.02), the arm holding still meanwhile."""

    def __init__(self, estimator: JacobianEstimator, period_s: float):
        super().__init__()
        self._estimator = estimator
        self._learning = self.DeclareAbstractInputPort(
            "learning", AbstractValue.Make(LearningRequest()))
        self._model = self.DeclareAbstractState(AbstractValue.Make(JacobianModel()))
        self.DeclareStateOutputPort("model", self._model)
        ticket = {self.abstract_state_ticket(self._model)}
        self.DeclareVectorOutputPort("J", 9, self._calc_J, prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("condition_number", 1, self._calc_condition,
                                     prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("covariance", lambda: AbstractValue.Make(_NONE),
                                       self._calc_covariance, prerequisites_of_calc=ticket)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=period_s, offset_sec=0.5 * period_s, update=self._update)
        # The same update on demand, for the kinematic level's runner.
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)

    @property
    def estimator(self) -> JacobianEstimator:
        return self._estimator

    def model(self, context) -> JacobianModel:
        return context.get_abstract_state(int(self._model)).get_value()

    def updates(self, context) -> int:
        """How many learning steps the estimate has taken."""
        return self.model(context).learned

    def _update(self, context, state) -> EventStatus:
        request = self._learning.Eval(context)
        model = self.model(context)
        if request.number <= model.learned or request.step is None:
            return EventStatus.DidNothing()
        estimate = learn(self._estimator, model.estimate, request.step)
        state.get_mutable_abstract_state(int(self._model)).set_value(
            JacobianModel(learned=request.number, estimate=estimate,
                          time_s=context.get_time()))
        return EventStatus.Succeeded()

    def _calc_J(self, context, output) -> None:
        estimate = self.model(context).estimate
        output.SetFromVector(np.full(9, np.nan) if estimate is None
                             else np.asarray(estimate.J, float).reshape(9))

    def _calc_condition(self, context, output) -> None:
        estimate = self.model(context).estimate
        output.SetAtIndex(0, np.nan if estimate is None else condition_number(estimate.J))

    def _calc_covariance(self, context, output) -> None:
        estimate = self.model(context).estimate
        output.set_value(_NONE if estimate is None or estimate.P is None else estimate.P)
