"""Records one side-by-side video frame per look, for people to watch."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from activeeye_drake.views.video import look_caption, look_frame


class LookRecorder(LeafSystem):
    """Inputs ``left_observation``, ``right_observation`` (CameraObservation),
    ``left_frame``, ``right_frame`` (CameraFrame), ``pseudo_image``
    (PseudoImage) and ``memory`` (the supervisor's Memory). A periodic publish
    event, once a frame period at ``offset_s`` after each capture, renders
    both cameras whole when a new look has been measured and keeps a frame
    for the video (``frames``, a list outside the Context: the recording is
    the publish event's side effect, as a visualiser's is). Drake handles a
    publish at the end of the step that reaches its time, before that time's
    updates, so ``offset_s`` must come after the trackers' update and before
    the supervisor's next tick, which consumes the look. ``cameras`` are the
    rig's two ZoomCameras (they render the views, from the root context that
    :meth:`reset` is given)."""

    def __init__(self, cameras: dict, frame_period_s: float, offset_s: float, trail=None):
        """``trail(root_context, camera)``, where given: the pixels (N x 2)
        of a path drawn into that camera's view (a moving target's, so far)."""
        super().__init__()
        self._trail = trail
        if not 0 < offset_s < frame_period_s:
            raise ValueError(f"offset {offset_s} s must lie inside the frame period "
                             f"{frame_period_s} s")
        self._cameras = cameras
        self.frames: list[np.ndarray] = []
        self._last_time = float("nan")
        self._ports = {name: self.DeclareAbstractInputPort(name, AbstractValue.Make(object()))
                       for name in ("left_observation", "right_observation", "left_frame",
                                    "right_frame", "pseudo_image", "memory")}
        self.root_context = None
        self.DeclarePeriodicPublishEvent(period_sec=frame_period_s, offset_sec=offset_s,
                                         publish=self._publish)

    def reset(self, root_context) -> None:
        """Starts a new recording for the trial run in ``root_context``."""
        self.frames, self._last_time, self.root_context = [], float("nan"), root_context

    def _publish(self, context):
        left = self._ports["left_observation"].Eval(context)
        right = self._ports["right_observation"].Eval(context)
        if not np.isfinite(left.time_s) or left.time_s == self._last_time \
                or left.time_s != right.time_s or self.root_context is None:
            return
        self._last_time = left.time_s
        frames = [self._ports[f"{side}_frame"].Eval(context) for side in ("left", "right")]
        views, trails = [], []
        for name in ("left_camera", "right_camera"):
            camera = self._cameras[name]
            camera_context = camera.GetMyContextFromRoot(self.root_context)
            views.append(camera.render(camera_context, full_frame=True, windows=()).rgb)
            trails.append(None if self._trail is None else self._trail(self.root_context, name))
        memory = self._ports["memory"].Eval(context)
        pseudo = self._ports["pseudo_image"].Eval(context)
        caption = look_caption(memory.looks + 1, left.time_s, memory.stage,
                               pseudo.u if pseudo.valid else None,
                               frames[0].truth.focal_length_mm)
        self.frames.append(look_frame(views[0], views[1], (left, right),
                                      (frames[0].windows, frames[1].windows), caption,
                                      tuple(trails)))
