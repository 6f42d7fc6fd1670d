"""Each camera's view drawn in Meshcat: a frustum that follows pan, tilt and zoom."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, Rgba
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

# How far each frustum reaches, m: a little past the target, 2 m from the head.
FRUSTUM_DEPTH_M = 2.2


def frustum_segments(focal_length_mm: float, width_mm: float, height_mm: float,
                     depth_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (3 x 8, camera frame, +z forward) of a pinhole
    camera's view pyramid to ``depth_m``: four edges from the optical centre
    and the rectangle where they end."""
    x = 0.5 * width_mm / focal_length_mm * depth_m
    y = 0.5 * height_mm / focal_length_mm * depth_m
    corners = np.array([[x, y, depth_m], [-x, y, depth_m], [-x, -y, depth_m],
                        [x, -y, depth_m]]).T
    starts = np.hstack([np.zeros((3, 4)), corners])
    ends = np.hstack([corners, np.roll(corners, -1, axis=1)])
    return starts, ends


class FrustumVisualizer(LeafSystem):
    """Inputs ``body_poses`` (the plant's) and ``<camera>.focal_length_mm``
    (each lens's true focal length). Publishes each camera's frustum to
    Meshcat at ``/drake/frustums/<camera>`` every ``period_s`` (and on a
    forced publish), into the recording too while Meshcat records: the pose
    from the tilt link's, the spread from the focal length (a scale on the
    frustum drawn at ``reference_focal_mm``)."""

    def __init__(self, meshcat: Meshcat, cameras: dict, sensor_mm: tuple[float, float],
                 reference_focal_mm: float, period_s: float = 1.0 / 32):
        """``cameras``: name -> (tilt link's BodyIndex, X_TC, RGBA tuple)."""
        super().__init__()
        self._meshcat = meshcat
        self._cameras = cameras
        self._reference_focal_mm = reference_focal_mm
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._focal = {name: self.DeclareVectorInputPort(f"{name}.focal_length_mm", 1)
                       for name in cameras}
        starts, ends = frustum_segments(reference_focal_mm, *sensor_mm, FRUSTUM_DEPTH_M)
        for name, (_, _, rgba) in cameras.items():
            meshcat.SetLineSegments(f"{self._path(name)}/pyramid", starts, ends, 2.0,
                                    Rgba(*rgba))
        self.DeclarePeriodicPublishEvent(period_sec=period_s, offset_sec=0.0,
                                         publish=self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    @staticmethod
    def _path(camera: str) -> str:
        return f"/drake/frustums/{camera}"

    def _publish(self, context):
        poses = self._poses.Eval(context)
        t = context.get_time()
        for name, (tilt_body, X_TC, _) in self._cameras.items():
            X_WC = poses[int(tilt_body)] @ X_TC
            self._meshcat.SetTransform(self._path(name), X_WC, t)
            # Zooming in narrows the view: the pyramid's spread scales as f_ref / f.
            spread = self._reference_focal_mm / float(self._focal[name].Eval(context)[0])
            self._meshcat.SetProperty(f"{self._path(name)}/pyramid", "scale",
                                      [spread, spread, 1.0], t)
