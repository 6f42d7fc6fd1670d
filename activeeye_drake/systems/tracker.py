"""The corner tracker of one camera, sampled once per frame."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.corner_tracking import (TrackerConfig, no_observation, observation_windows,
                                             observe_image)
from activeeye_drake.sensor import PixelWindow


class CornerTracker(LeafSystem):
    """Input ``frame`` (CameraFrame). Outputs ``observation`` (CameraObservation,
    state) and ``windows`` (tuple of PixelWindow, from state only: where the
    camera should integrate finely in its next frame).

    Updates ``delay_s`` after each capture (a periodic unrestricted update at
    the frame period), so it reads the frame captured at that period's start.
    A numeric parameter ``active`` (1) can be set to 0 per context with
    :meth:`Freeze`: the tracker then holds its last observation, as a hung
    tracking process would (for fault-injection tests).
    """

    def __init__(self, config: TrackerConfig, frame_period_s: float, delay_s: float,
                 principal_point_px):
        super().__init__()
        self._config = config
        self._frame = self.DeclareAbstractInputPort("frame", AbstractValue.Make(object()))
        self._active = self.DeclareNumericParameter(BasicVector([1.0]))
        self._observation = self.DeclareAbstractState(
            AbstractValue.Make(no_observation(principal_point_px)))
        self.DeclareStateOutputPort("observation", self._observation)
        self.DeclareAbstractOutputPort(
            "windows", lambda: AbstractValue.Make(tuple[PixelWindow, ...]()),
            self._calc_windows,
            prerequisites_of_calc={self.abstract_state_ticket(self._observation)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=frame_period_s, offset_sec=delay_s, update=self._track)

    def Freeze(self, context) -> None:
        context.get_mutable_numeric_parameter(self._active).SetAtIndex(0, 0.0)

    def _track(self, context, state):
        if context.get_numeric_parameter(self._active).GetAtIndex(0) == 0.0:
            return
        frame = self._frame.Eval(context)
        previous = context.get_abstract_state(int(self._observation)).get_value()
        if frame.time_s == previous.time_s:
            return  # no new frame since the last look
        if not frame.captured:
            observation = no_observation(frame.principal_point_px)
        else:
            observation = observe_image(frame.rgb, frame.time_s, frame.principal_point_px,
                                        self._config, previous)
        state.get_mutable_abstract_state(int(self._observation)).set_value(observation)

    def _calc_windows(self, context, output):
        observation = context.get_abstract_state(int(self._observation)).get_value()
        output.set_value(observation_windows(observation, self._config))
