"""Ground truth of the frames a camera captured, for a trial's record."""

from __future__ import annotations

import dataclasses as dc

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from activeeye_drake.values import SharedOnCopy


@dc.dataclass(frozen=True)
class CaptureEntries(SharedOnCopy):
    """``(time_s, focal_length_mm)`` of each captured frame, in order."""

    entries: tuple[tuple[float, float], ...] = ()


class CaptureLog(LeafSystem):
    """Input ``frame`` (CameraFrame); output ``log`` (CaptureEntries: ``(time_s,
    focal_length_mm)``, one per captured frame, in order). It reads the
    frame's ground truth (the focal length it was rendered with), so it serves
    scoring only (the true zoom factor of each zoom); the method never reads it.

    It looks at the frame once a frame period, ``delay_s`` after each capture
    (a periodic unrestricted update), so it runs at the camera's rate only.
    """

    def __init__(self, frame_period_s: float, delay_s: float):
        super().__init__()
        self._frame = self.DeclareAbstractInputPort("frame", AbstractValue.Make(object()))
        self._log = self.DeclareAbstractState(AbstractValue.Make(CaptureEntries()))
        self.DeclareStateOutputPort("log", self._log)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=frame_period_s, offset_sec=delay_s, update=self._update)
        # The same update on demand, for the kinematic level's runner.
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)

    def _update(self, context, state):
        frame = self._frame.Eval(context)
        log = context.get_abstract_state(int(self._log)).get_value().entries
        if not frame.captured or (log and log[-1][0] == frame.time_s):
            return
        state.get_mutable_abstract_state(int(self._log)).set_value(
            CaptureEntries(log + ((frame.time_s, frame.truth.focal_length_mm),)))
