"""Ground truth of the task over time, for a trial's record: where the
reference and target corners stood, sampled at a fixed rate."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from activeeye_drake.values import SharedOnCopy


@dc.dataclass(frozen=True)
class CornerSamples(SharedOnCopy):
    """``(time_s, p_W reference corner (3,), p_W target corner (3,))``, in order."""

    samples: tuple = ()


class GroundTruthLog(LeafSystem):
    """Input ``body_poses`` (the plant's); output ``log`` (CornerSamples),
    one sample every ``period_s`` (a periodic unrestricted update; forced on
    demand by the kinematic level's runner). The referee's: the method never
    reads it.

    Where a Simulator steps the plant (``steps``), each sample is taken half
    a plant step before its grid time, between two steps, and stamped with
    the time the plant's state then stands for (the discrete plant's step at
    t_n gives the state of t_n + h, seen until the next): an update at the
    very instant of a step would see the state before or after it as the
    two grids' rounding falls."""

    def __init__(self, plant: MultibodyPlant, period_s: float, steps: bool = True,
                 frames=("reference_corner", "target_corner")):
        super().__init__()
        self.period_s = period_s
        # How long before its grid time a sample is taken, s.
        self.early_s = 0.5 * plant.time_step() if steps else 0.0
        self._frames = []
        context = plant.CreateDefaultContext()
        for name in frames:
            frame = plant.GetFrameByName(name)
            X_BF = frame.CalcPose(context, frame.body().body_frame())
            self._frames.append((int(frame.body().index()), X_BF.translation().copy()))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._log = self.DeclareAbstractState(AbstractValue.Make(CornerSamples()))
        self.DeclareStateOutputPort("log", self._log)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=period_s,
                                                    offset_sec=(period_s - self.early_s
                                                                if steps else 0.0),
                                                    update=self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)

    def _update(self, context, state) -> None:
        poses = self._poses.Eval(context)
        log = context.get_abstract_state(int(self._log)).get_value().samples
        t = context.get_time() + self.early_s
        if log and abs(log[-1][0] - t) < 1e-9:
            return
        corners = tuple(np.array(poses[body] @ p, float) for body, p in self._frames)
        state.get_mutable_abstract_state(int(self._log)).set_value(
            CornerSamples(log + ((t, *corners),)))
