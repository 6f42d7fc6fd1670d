"""A colour camera whose intrinsics follow its zoom lens, frame by frame."""

from __future__ import annotations

import dataclasses as dc
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (ClippingRange, ColorRenderCamera, FrameId, QueryObject,
                              RenderCameraCore)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.registry import render_engine
from activeeye_drake.rig.optics import intrinsics_matrix, principal_point_px
from activeeye_drake.scenario import SensorConfig
from activeeye_drake.rig.sensor_effects import (add_sensor_noise, apply_psf, distort_face,
                                                distortion_maps, psf_reach_px, remap)
from activeeye_drake.rig.sensor import (PixelWindow, ProjectedFace, TrackedFace, bounding_window,
                                        composite_windows, edge_windows, integrate_pixels,
                                        integrate_window, project_tracked_face, render_camera_info,
                                        render_regions, window_camera, window_homography)
from activeeye_drake.timing import TimeAccount
from activeeye_drake.values import SharedOnCopy, frozen_array


@dc.dataclass(frozen=True)
class CameraTruth(SharedOnCopy):
    """What the simulator knows about a frame and the method must not use:
    for tests, ground truth and scoring only."""

    # Intrinsics the frame was rendered with (pixel-centre convention).
    K: np.ndarray
    # Pose of the camera (optical) frame in the world at capture, 4x4.
    X_WC: np.ndarray
    focal_length_mm: float
    # Where each tracked face lies in the image (the camera's ``tracked`` order).
    tracked: tuple[ProjectedFace, ...] = ()


@dc.dataclass(frozen=True)
class CameraFrame(SharedOnCopy):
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
    # The rectangles actually rendered; the rest of the frame is background.
    regions: tuple[PixelWindow, ...] = ()

    @property
    def captured(self) -> bool:
        """Whether the camera has captured (a projected-fidelity frame holds
        no pixels, only its time and truth)."""
        return math.isfinite(self.time_s)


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

    ``tracked`` lists the faces whose corners the trackers measure, each with
    the geometry frame of its body. When ``windows`` is not connected, the
    camera integrates finely a window along each of a tracked corner's two
    edges (from ``window_start_fraction`` of the edge's length out to
    ``window_reach_px``: where the tracker samples them), and with ``sensor.render_region: tracked``
    it renders only the rectangles that hold the tracked bodies, leaving the
    rest of the frame at the background colour: the trackers read nothing
    else, so the frame they see is the one a full render would give there.
    """

    def __init__(self, sensor: SensorConfig, parent_frame_id: FrameId,
                 X_PC: RigidTransform, renderer_name: str, *,
                 tracked: tuple[tuple[FrameId, TrackedFace], ...],
                 window_start_fraction: float, window_reach_px: float, window_margin_px: float,
                 background_rgb: tuple[int, int, int], timing: TimeAccount | None = None,
                 stream: int = 0, renders: bool = True):
        """``stream`` tells the cameras' noise draws apart (see SetSeed);
        ``renders``: whether the trackers measure its pixels (the level's
        choice; else a frame carries the truth alone, unless a full frame is
        asked for a picture)."""
        super().__init__()
        self._sensor = sensor
        self._renders = renders
        self._engine = render_engine(sensor.renderer)
        self._stream = int(stream)
        self._distortion_maps: dict = {}
        self._distorted = bool(sensor.distortion_k1 or sensor.distortion_k2)
        self._effects = self._distorted or bool(
            sensor.blur_sigma_px or sensor.read_noise_grey or sensor.shot_noise_grey)
        self._parent = parent_frame_id
        self._renderer = renderer_name
        self._tracked = tuple(tracked)
        self._window_start_fraction = window_start_fraction
        self._window_reach_px = window_reach_px
        self._window_margin_px = window_margin_px
        self._blank = np.empty((sensor.height_px, sensor.width_px, 3), np.uint8)
        self._blank[:] = np.array(background_rgb, np.uint8)
        self._timing = timing if timing is not None else TimeAccount()
        self._clipping = ClippingRange(sensor.near_clip_m, sensor.far_clip_m)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject()))
        self._focal = self.DeclareVectorInputPort("focal_length_mm", 1)
        self._windows = self.DeclareAbstractInputPort("windows", AbstractValue.Make(()))
        self._request = self.DeclareVectorInputPort("capture_request", 1)
        self._mount = self.DeclareAbstractParameter(AbstractValue.Make(RigidTransform(X_PC)))
        self._seed = self.DeclareNumericParameter(BasicVector([0.0]))
        self._connected = self.DeclareNumericParameter(BasicVector([1.0]))
        empty = CameraFrame(rgb=frozen_array(np.zeros((0, 0, 3), np.uint8)),
                            time_s=float("nan"), principal_point_px=self.principal_point())
        self._frame = self.DeclareAbstractState(AbstractValue.Make(empty))
        self.DeclareStateOutputPort("frame", self._frame)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=sensor.frame_period_s, offset_sec=0.0, update=self._capture)
        # The same capture on demand, for the kinematic level's runner.
        self.DeclareForcedUnrestrictedUpdateEvent(self._capture)

    def SetSeed(self, context, seed: int) -> None:
        """The trial's seed: frame n's sensor noise is drawn from (seed, camera, n)."""
        context.get_mutable_numeric_parameter(self._seed).SetAtIndex(0, float(seed))

    def Disconnect(self, context) -> None:
        """From now on (in this context) the camera delivers no frames, as an
        unplugged or failed camera would: its last frame, if any, stays."""
        context.get_mutable_numeric_parameter(self._connected).SetAtIndex(0, 0.0)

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
                                 s.width_px, s.height_px, s.pixel_height_mm)

    def _capture(self, context, state):
        if context.get_numeric_parameter(self._connected).GetAtIndex(0) == 0.0:
            return
        request = float("nan")
        if self._request.HasValue(context):
            request = float(self._request.Eval(context)[0])
            last = context.get_abstract_state(int(self._frame)).get_value().request
            if request == last:
                return
        frame = dc.replace(self.render(context), request=request)
        state.get_mutable_abstract_state(int(self._frame)).set_value(frame)

    def render(self, context, full_frame: bool = False,
               windows: tuple[PixelWindow, ...] | None = None) -> CameraFrame:
        """Renders a frame now, from this system's context (for the periodic
        capture, and for tests, benchmarks and pictures that need an image on
        demand; ``full_frame`` renders every pixel whatever the scenario says,
        and ``windows``, if given, are the finely integrated ones instead of
        the ``windows`` input's or the tracked corners')."""
        s = self._sensor
        K = self.intrinsics(context)
        query_object = self._query.Eval(context)
        X_PC = self.GetMountPose(context)
        X_WC = (query_object.GetPoseInWorld(self._parent) @ X_PC).GetAsMatrix4()
        seen = tuple(project_tracked_face(K, X_WC,
                                          query_object.GetPoseInWorld(frame_id).GetAsMatrix4(),
                                          face)
                     for frame_id, face in self._tracked)
        # The truth is where the lens shows the faces; the ideal image is
        # rendered, its windows placed, where the pinhole puts them.
        shown = (tuple(distort_face(face, K, s.distortion_k1, s.distortion_k2) for face in seen)
                 if self._distorted else seen)
        truth = CameraTruth(K=K, X_WC=X_WC, focal_length_mm=float(self._focal.Eval(context)[0]),
                            tracked=shown)
        if not self._renders and not full_frame:
            return CameraFrame(rgb=frozen_array(np.zeros((0, 0, 3), np.uint8)),
                               time_s=context.get_time(),
                               principal_point_px=self.principal_point(), truth=truth)
        if windows is not None:
            requested = windows
        elif self._windows.HasValue(context):
            requested = self._windows.Eval(context)
        else:
            requested = [window for face in seen
                         for window in edge_windows(face.corner_px, face.face_px[[1, 3]],
                                                    self._window_start_fraction,
                                                    self._window_reach_px,
                                                    self._window_margin_px)]
        if full_frame or s.render_region == "full" or self._distorted:
            # The lens's distortion moves pixels across the whole image.
            regions = [PixelWindow(0, 0, s.width_px, s.height_px)]
        else:
            # Blur spreads each pixel's light as far as its kernel reaches:
            # the rectangles hold every pixel that reaches a fine window or a
            # tracked face and the blurred halo around it, so those come out
            # as in a whole frame (sensor noise is drawn for every pixel).
            reach = psf_reach_px(s.blur_sigma_px)
            boxes = [bounding_window(face.outline_px, 2.0 + 2 * reach) for face in seen]
            if reach:
                boxes += [w.grown(reach) for w in requested if w is not None]
            regions = render_regions(boxes, self.principal_point(), s.width_px, s.height_px)
            # The boxes' own pixels, beside those rendered (the rectangles are
            # grown to hold the principal point): for the speed benchmark.
            self._timing.count("region_box_pixels", sum(
                box.width * box.height for box in (b.clipped(s.width_px, s.height_px)
                                                   for b in boxes if b is not None)
                if box is not None))
        with self._timing.part("sensor"):
            rgb = self._blank.copy()
        for region in regions:
            rgb[region.y0:region.y0 + region.height, region.x0:region.x0 + region.width] = \
                self._render_region(query_object, K, X_PC, region)
        windows = [w for w in (None if w is None else w.clipped(s.width_px, s.height_px)
                               for w in requested) if w is not None]
        fine = [self._render_window(query_object, K, X_PC, w) for w in windows]
        with self._timing.part("sensor"):
            composite_windows(rgb, windows, fine, s.window_oversampling,
                              s.window_along_edge_oversampling)
        if self._effects:
            rgb = self._real_camera(context, rgb, K)
        return CameraFrame(
            rgb=frozen_array(rgb), time_s=context.get_time(),
            principal_point_px=self.principal_point(),
            truth=truth, windows=tuple(windows), regions=tuple(regions))

    def _real_camera(self, context, rgb: np.ndarray, K: np.ndarray) -> np.ndarray:
        """The lens's distortion and blur, then the sensor's noise."""
        s = self._sensor
        with self._timing.part("sensor"):
            if self._distorted:
                # The maps depend on K alone (the focal length): kept per K.
                key = tuple(np.round(K[:2, :3].ravel(), 9))
                if key not in self._distortion_maps:
                    self._distortion_maps[key] = distortion_maps(
                        K, s.distortion_k1, s.distortion_k2, s.width_px, s.height_px)
                rgb = remap(rgb, *self._distortion_maps[key])
            rgb = apply_psf(rgb, s.blur_sigma_px)
            seed = int(context.get_numeric_parameter(self._seed).GetAtIndex(0))
            n = int(round(context.get_time() / s.frame_period_s))
            rng = np.random.default_rng([seed, self._stream, n, 1])
            return add_sensor_noise(rgb, s.read_noise_grey, s.shot_noise_grey, rng)

    def _rendered(self, query_object, K_render: np.ndarray, width_px: int, height_px: int,
                  oversampling: int, X_PV: RigidTransform, kind: str) -> np.ndarray:
        """One render of the scene through camera V (pose X_PV in the parent
        frame) whose sensor pixels obey ``K_render``; (s*h, s*w, 3) uint8.
        ``kind`` (``region`` or ``window``) names the counters it adds to."""
        core = RenderCameraCore(self._renderer,
                                render_camera_info(K_render, width_px, height_px, oversampling),
                                self._clipping, RigidTransform())
        start = time.perf_counter()
        self._engine.before_render()
        image = query_object.RenderColorImage(
            ColorRenderCamera(core, show_window=False), self._parent, X_PV).data
        seconds, pixels = time.perf_counter() - start, image.shape[0] * image.shape[1]
        self._timing.add("render", seconds)
        self._timing.count(f"{kind}_render_s", seconds)
        for prefix in ("", f"{kind}_"):
            self._timing.count(f"{prefix}render_calls")
            self._timing.count(f"{prefix}pixels_rendered", pixels)
        return image[:, :, :3]

    def _render_region(self, query_object, K, X_PC, region: PixelWindow) -> np.ndarray:
        """A rectangle of the sensor's pixels at ``sensor.oversampling``: the
        same camera with its principal point shifted into the rectangle."""
        s = self._sensor.oversampling
        K_region = K.copy()
        K_region[0, 2] -= region.x0
        K_region[1, 2] -= region.y0
        fine = self._rendered(query_object, K_region, region.width, region.height, s, X_PC,
                              "region")
        with self._timing.part("sensor"):
            return integrate_pixels(fine, s)

    def _render_window(self, query_object, K, X_PC, window: PixelWindow) -> np.ndarray:
        """The window's pixels, integrated finely: rendered by a camera turned
        towards the window (so CameraInfo accepts its principal point) and
        mapped back by the rotation's homography, exact for a pinhole."""
        s = self._sensor.window_oversampling
        camera_V = window_camera(K, window, s, self._sensor.window_along_edge_oversampling)
        X_PV = X_PC @ RigidTransform(RotationMatrix(camera_V.R_CV), [0.0, 0.0, 0.0])
        rendered = self._rendered(query_object, camera_V.K, camera_V.width_px,
                                  camera_V.height_px, 1, X_PV, "window")
        with self._timing.part("sensor"):
            return integrate_window(rendered, window_homography(K, camera_V, window, s),
                                    window, s)
