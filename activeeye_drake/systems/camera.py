"""A colour camera whose intrinsics follow its zoom lens, frame by frame."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (ClippingRange, ColorRenderCamera, FrameId, QueryObject,
                              RenderCameraCore)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from activeeye_drake.optics import intrinsics_matrix, principal_point_px
from activeeye_drake.scenario import SensorConfig
from activeeye_drake.sensor import (PixelWindow, integrate_pixels, integrate_window,
                                    render_camera_info, window_camera, window_sample_map)


@dc.dataclass(frozen=True)
class CameraTruth:
    """What the simulator knows about a frame and the method must not use:
    for tests, ground truth and scoring only."""

    # Intrinsics the frame was rendered with (pixel-centre convention).
    K: np.ndarray
    # Pose of the camera (optical) frame in the world at capture, 4x4.
    X_WC: np.ndarray
    focal_length_mm: float


@dc.dataclass(frozen=True)
class CameraFrame:
    """One captured image and what a user of the camera legitimately knows."""

    # (H, W, 3) uint8 RGB; empty (0, 0, 3) before the first capture.
    rgb: np.ndarray
    # Simulation time of the capture, s; NaN before the first capture.
    time_s: float
    # The principal point, pixel-centre coordinates (the image centre).
    principal_point_px: np.ndarray
    truth: CameraTruth | None = None
    # Windows whose pixels were integrated at the finer window oversampling.
    windows: tuple[PixelWindow, ...] = ()
    # The capture request this frame answered (see ZoomCamera).
    request: float = float("nan")

    @property
    def captured(self) -> bool:
        return self.rgb.size > 0


class ZoomCamera(LeafSystem):
    """Renders a colour image through the SceneGraph QueryObject once per frame
    period (a periodic unrestricted update) and holds it as state, so nothing
    else can make it render.

    Inputs: ``geometry_query`` (QueryObject), ``focal_length_mm`` (1, the lens's
    current focal length), and optionally ``windows`` (a tuple of PixelWindow:
    regions whose pixels are integrated at ``sensor.window_oversampling``, the
    rest of the frame at ``sensor.oversampling``) and ``capture_request`` (1):
    when connected, the camera captures at a frame time only if the request
    differs from the one its last frame answered, so a look-and-move servo
    renders only when it looks. Output: ``frame`` (CameraFrame). Parameter: the mount
    pose ``X_PC`` of the optical frame in the parent (tilt link) frame, which
    carries the mounting imperfections; change it per context with
    :meth:`SetMountPose`.
    """

    def __init__(self, sensor: SensorConfig, parent_frame_id: FrameId,
                 X_PC: RigidTransform, renderer_name: str):
        super().__init__()
        self._sensor = sensor
        self._parent = parent_frame_id
        self._renderer = renderer_name
        self._clipping = ClippingRange(sensor.near_clip_m, sensor.far_clip_m)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject()))
        self._focal = self.DeclareVectorInputPort("focal_length_mm", 1)
        self._windows = self.DeclareAbstractInputPort("windows", AbstractValue.Make(()))
        self._request = self.DeclareVectorInputPort("capture_request", 1)
        self._mount = self.DeclareAbstractParameter(AbstractValue.Make(RigidTransform(X_PC)))
        empty = CameraFrame(rgb=np.zeros((0, 0, 3), np.uint8), time_s=float("nan"),
                            principal_point_px=self.principal_point())
        self._frame = self.DeclareAbstractState(AbstractValue.Make(empty))
        self.DeclareStateOutputPort("frame", self._frame)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=sensor.frame_period_s, offset_sec=0.0, update=self._capture)

    def principal_point(self) -> np.ndarray:
        return principal_point_px(self._sensor.width_px, self._sensor.height_px)

    def SetMountPose(self, context, X_PC: RigidTransform) -> None:
        context.get_mutable_abstract_parameter(int(self._mount)).set_value(X_PC)

    def GetMountPose(self, context) -> RigidTransform:
        return context.get_abstract_parameter(int(self._mount)).get_value()

    def intrinsics(self, context) -> np.ndarray:
        """K at the lens's current focal length (pixel-centre convention)."""
        s = self._sensor
        return intrinsics_matrix(self._focal.Eval(context)[0], s.pixel_pitch_mm,
                                 s.width_px, s.height_px)

    def _capture(self, context, state):
        request = float("nan")
        if self._request.HasValue(context):
            request = float(self._request.Eval(context)[0])
            last = context.get_abstract_state(int(self._frame)).get_value().request
            if request == last:
                return
        frame = dc.replace(self.render(context), request=request)
        state.get_mutable_abstract_state(int(self._frame)).set_value(frame)

    def render(self, context) -> CameraFrame:
        """Renders a frame now, from this system's context (for the periodic
        capture, and for tests and benchmarks that need an image on demand)."""
        s = self._sensor
        K = self.intrinsics(context)
        core = RenderCameraCore(self._renderer,
                                render_camera_info(K, s.width_px, s.height_px, s.oversampling),
                                self._clipping, RigidTransform())
        query_object = self._query.Eval(context)
        X_PC = self.GetMountPose(context)
        fine = query_object.RenderColorImage(
            ColorRenderCamera(core, show_window=False), self._parent, X_PC).data
        rgb = integrate_pixels(fine[:, :, :3], s.oversampling)
        requested = self._windows.Eval(context) if self._windows.HasValue(context) else ()
        windows = []
        for window in requested:
            window = window.clipped(s.width_px, s.height_px)
            if window is None:
                continue
            rgb[window.y0:window.y0 + window.height, window.x0:window.x0 + window.width] = \
                self._render_window(query_object, K, X_PC, window)
            windows.append(window)
        X_WC = query_object.GetPoseInWorld(self._parent) @ X_PC
        return CameraFrame(
            rgb=rgb, time_s=context.get_time(), principal_point_px=self.principal_point(),
            truth=CameraTruth(K=K, X_WC=X_WC.GetAsMatrix4(),
                              focal_length_mm=float(self._focal.Eval(context)[0])),
            windows=tuple(windows))

    def _render_window(self, query_object, K, X_PC, window: PixelWindow) -> np.ndarray:
        """The window's pixels, integrated finely: rendered by a camera turned
        towards the window (so CameraInfo accepts its principal point) and
        mapped back by the rotation's homography, exact for a pinhole."""
        s = self._sensor.window_oversampling
        camera_V = window_camera(K, window, s)
        core = RenderCameraCore(
            self._renderer,
            render_camera_info(camera_V.K, camera_V.width_px, camera_V.height_px, 1),
            self._clipping, RigidTransform())
        X_PV = X_PC @ RigidTransform(RotationMatrix(camera_V.R_CV), [0.0, 0.0, 0.0])
        rendered = query_object.RenderColorImage(
            ColorRenderCamera(core, show_window=False), self._parent, X_PV).data[:, :, :3]
        map_x, map_y = window_sample_map(K, camera_V, window, s)
        return integrate_window(rendered, map_x, map_y, s)
