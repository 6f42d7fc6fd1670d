"""The corner tracker of one camera, sampled once per frame."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.rig.corner_tracking import (CameraObservation, TrackerConfig, no_observation,
                                                 observe_image)
from activeeye_drake.fidelity.projected_tracking import project_observation
from activeeye_drake.scenario import TrackerErrorModel
from activeeye_drake.timing import TimeAccount
from activeeye_drake.values import frozen_array


def displace_corner(observation: CameraObservation, disk: str, distance_px: float,
                    angle_rad: float) -> CameraObservation:
    """The observation with one disk's corner (``target`` or ``reference``)
    moved ``distance_px`` in direction ``angle_rad``; a missing one stays so."""
    seen = getattr(observation, disk)
    if not seen.found:
        return observation
    moved = frozen_array(seen.corner_px + distance_px * np.array([np.cos(angle_rad),
                                                                   np.sin(angle_rad)]))
    return dc.replace(observation, **{disk: dc.replace(seen, corner_px=moved)})


def biased_sizes(observation: CameraObservation, bias_px: float) -> CameraObservation:
    """The observation with ``bias_px`` added to each disk's apparent size."""
    return dc.replace(observation, **{
        name: dc.replace(disk, size_px=disk.size_px + bias_px)
        for name, disk in (("target", observation.target), ("reference", observation.reference))
        if disk.found and np.isfinite(disk.size_px)})


class CornerTracker(LeafSystem):
    """Input ``frame`` (CameraFrame). Output ``observation`` (CameraObservation,
    state).

    Updates ``delay_s`` after each capture (a periodic unrestricted update at
    the frame period), so it reads the frame captured at that period's start.
    A numeric parameter ``active`` (1) can be set to 0 per context with
    :meth:`Freeze`: the tracker then holds its last observation, as a hung
    tracking process would (for fault-injection tests).

    With an ``error_model`` it is the projected fidelity level's tracker: it
    reads the frame's ground truth (the tracked faces' projections) instead of
    its pixels and draws its errors from the model, seeded per context with
    :meth:`SetSeed` (``stream`` tells the cameras' draws apart).

    Two faults a real tracker has, off by default: ``latency_frames``, the
    observation of a frame delivered that many frame periods late (the frame
    stays in the camera until the next look asks for one, so in look and move
    latency costs time); and ``outliers`` (fraction, px), that share of
    observations with one corner, drawn at random, displaced by that many px
    in a random direction; and ``size_bias_px``, added to every apparent
    size it reports (an error in the zoom factor k measured from them).
    """

    def __init__(self, config: TrackerConfig, frame_period_s: float, delay_s: float,
                 principal_point_px, timing: TimeAccount | None = None,
                 error_model: TrackerErrorModel | None = None, image_size_px=(640, 480),
                 stream: int = 0, latency_frames: int = 0,
                 outliers: tuple[float, float] = (0.0, 0.0), size_bias_px: float = 0.0):
        super().__init__()
        self._size_bias_px = float(size_bias_px)
        self._latency_s = latency_frames * frame_period_s
        self._outlier_fraction, self._outlier_px = (float(x) for x in outliers)
        self._config = config
        self._timing = timing if timing is not None else TimeAccount()
        self._error_model = error_model
        self._image_size = tuple(int(x) for x in image_size_px)
        self._frame_period_s = frame_period_s
        self._stream = int(stream)
        self._frame = self.DeclareAbstractInputPort("frame", AbstractValue.Make(object()))
        self._active = self.DeclareNumericParameter(BasicVector([1.0]))
        self._seed = self.DeclareNumericParameter(BasicVector([0.0]))
        self._observation = self.DeclareAbstractState(
            AbstractValue.Make(no_observation(principal_point_px)))
        self.DeclareStateOutputPort("observation", self._observation)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=frame_period_s, offset_sec=delay_s, update=self._track)
        # The same update on demand, for the kinematic level's runner.
        self.DeclareForcedUnrestrictedUpdateEvent(self._track)

    def Freeze(self, context) -> None:
        context.get_mutable_numeric_parameter(self._active).SetAtIndex(0, 0.0)

    def SetSeed(self, context, seed: int) -> None:
        """The trial's seed, from which the projected level draws its errors."""
        context.get_mutable_numeric_parameter(self._seed).SetAtIndex(0, float(seed))

    def _observe(self, context, frame, previous):
        if self._error_model is None:
            return observe_image(frame.rgb, frame.time_s, frame.principal_point_px,
                                 self._config, previous)
        # Projected: the errors of frame n of this camera come from their own
        # generator, a pure function of (seed, camera, n).
        seed = int(context.get_numeric_parameter(self._seed).GetAtIndex(0))
        n = int(round(frame.time_s / self._frame_period_s))
        rng = np.random.default_rng([seed, self._stream, n])
        target, reference = frame.truth.tracked
        width, height = self._image_size
        return project_observation(target, reference, frame.time_s, frame.principal_point_px,
                                   width, height, self._config, self._error_model, rng)

    def _with_outlier(self, context, frame, observation):
        seed = int(context.get_numeric_parameter(self._seed).GetAtIndex(0))
        n = int(round(frame.time_s / self._frame_period_s))
        rng = np.random.default_rng([seed, self._stream, n, 2])
        if rng.random() >= self._outlier_fraction:
            return observation
        return displace_corner(observation, "target" if rng.random() < 0.5 else "reference",
                               self._outlier_px, rng.uniform(0.0, 2.0 * np.pi))

    def _track(self, context, state):
        if context.get_numeric_parameter(self._active).GetAtIndex(0) == 0.0:
            return
        frame = self._frame.Eval(context)
        previous = context.get_abstract_state(int(self._observation)).get_value()
        if frame.time_s == previous.time_s:
            return  # no new frame since the last look
        if context.get_time() < frame.time_s + self._latency_s - 1e-9:
            return  # still in the camera's pipeline
        if not frame.captured:
            observation = no_observation(frame.principal_point_px)
        else:
            with self._timing.part("tracking"):
                observation = self._observe(context, frame, previous)
                if self._outlier_fraction > 0:
                    observation = self._with_outlier(context, frame, observation)
                if self._size_bias_px:
                    observation = biased_sizes(observation, self._size_bias_px)
        state.get_mutable_abstract_state(int(self._observation)).set_value(observation)
