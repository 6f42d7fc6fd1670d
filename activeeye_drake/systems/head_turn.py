"""A turn of one pan-tilt unit during the servo, behind the method's back."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.scenario import HeadTurnConfig


class HeadTurn(LeafSystem):
    """Inputs ``pan_tilt_command`` (2, the supervisor's) and ``memory`` (the
    supervisor's Memory, to know when); output ``pan_tilt_command`` (2, what
    the unit is driven to): the command, plus ``config.turn_deg`` once the
    servo has been ``config.after_s`` in one of ``config.stages``. Discrete state:
    the time the turn happened (NaN before), checked every ``period_s``."""

    def __init__(self, config: HeadTurnConfig, period_s: float):
        super().__init__()
        self._config = config
        self._turn = np.radians(np.asarray(config.turn_deg, float))
        self._command = self.DeclareVectorInputPort("pan_tilt_command", 2)
        self._memory = self.DeclareAbstractInputPort("memory", AbstractValue.Make(object()))
        self._turned_at = self.DeclareDiscreteState(BasicVector([np.nan]))
        self.DeclareVectorOutputPort(
            "pan_tilt_command", 2, self._output,
            prerequisites_of_calc={self.xd_ticket(), self.input_port_ticket(self._command.get_index())})
        self.DeclareStateOutputPort("turned_at_s", self._turned_at)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period_s, offset_sec=period_s,
                                                update=self._update)
        # The same check on demand, for the kinematic level's runner.
        self.DeclareForcedDiscreteUpdateEvent(self._update)

    @property
    def config(self) -> HeadTurnConfig:
        return self._config

    def turned_at_s(self, context) -> float:
        return float(context.get_discrete_state(self._turned_at).GetAtIndex(0))

    def _update(self, context, discrete_state):
        if np.isfinite(self.turned_at_s(context)):
            return
        memory = self._memory.Eval(context)
        t = context.get_time()
        if memory.stage in self._config.stages and t - memory.stage_started_s >= \
                self._config.after_s:
            discrete_state.get_mutable_vector(self._turned_at).SetAtIndex(0, t)

    def _output(self, context, output):
        command = self._command.Eval(context)
        turned = np.isfinite(self.turned_at_s(context))
        output.SetFromVector(command + self._turn if turned else command)
