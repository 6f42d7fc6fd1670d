"""The uncalibrated servo's wide search, apart from its probe, servo and zoom
core: a reference that starts far away, or a target out of view, sends the
lenses to their widest focal length; the search gazes at the pair there; on
the way in each zoom stage is preceded by a gaze again, and J learned afresh,
with the approach's offset and zoom trigger scaled to the final focal
length. ``WideSearch`` is a part of ``UncalibratedController`` (it uses the
controller's state and stages), kept in its own module for reading.
"""

from __future__ import annotations

import numpy as np

from activeeye_drake.servo.gaze import GazeState
from activeeye_drake.servo.protocol import Action, MoveArm, Zoom
from activeeye_drake.servo_math import offset_goal, servo_displacement, zoom_factor


def zoom_plan(initial_mm: float, final_mm: float, step_mm: float) -> list:
    """Focal lengths to zoom through from ``initial_mm`` to ``final_mm``, in
    steps of at most ``step_mm`` (empty when they are equal)."""
    if final_mm < initial_mm:
        raise ValueError(f"final focal length {final_mm} mm is below the initial "
                         f"{initial_mm} mm: the servo zooms in, never out")
    n = int(np.ceil((final_mm - initial_mm) / step_mm - 1e-9))
    return [float(x) for x in np.linspace(initial_mm, final_mm, n + 1)[1:]]


class WideSearch:
    """The wide search of the uncalibrated servo (see the module)."""

    # How far inside the image border the wide search keeps both corners, px.
    PAIR_MARGIN_PX = 20.0

    def _widen(self, s, look) -> Action:
        """Zoom out to the widest focal length and search again from there.
        The head's image Jacobians the search learned, if it did, carry over,
        scaled by the zoom factor the first look there measures (eq. 5's k,
        from the target's size), so that no probing turn pushes a corner
        found just inside the border out again."""
        s.wide, s.stage, s.reference_missed = True, "search", 0
        s.widen_from = (dict(s.gaze.G) if s.gaze.substep >= 3 else {}, look.target_size_px)
        s.gaze = GazeState()
        s.zoom_plan_mm = zoom_plan(self._widest_mm, self.c.final_focal_length_mm,
                                   self.law.zoom_step_mm)
        s.focal_mm = self._widest_mm
        return Zoom("search", self._widest_mm)

    def _carry_gaze_over(self, s, look) -> None:
        """The first look at the widest: the search's image Jacobians, scaled by k."""
        G, size_before = s.widen_from
        s.widen_from = None
        if G and np.isfinite(size_before) and np.isfinite(look.target_size_px):
            k = zoom_factor(size_before, look.target_size_px)
            s.gaze = GazeState(substep=3, G={c: k * np.asarray(g) for c, g in G.items()})

    def _regaze(self, s, look) -> Action:
        """After a wide search, before each zoom stage: the pair (close by
        now) back to the search's goal, so that it stays in view as the
        lenses zoom in by the next stage's k."""
        action = self.gaze.to_pair(s.gaze, look, "regaze", self.PAIR_MARGIN_PX,
                                   self._half_height_px)
        if action is not None:
            return action
        s.size_before_px = look.target_size_px
        s.stage = "zoom"
        s.focal_mm = s.zoom_plan_mm.pop(0)
        return Zoom("zoom", s.focal_mm)

    def _image_plane_step(self, s, look) -> MoveArm | None:
        """A wide approach's step while eq. (1) is ill-conditioned (a corner
        near the principal-point row, which a far reference may have to
        cross): the left image's errors are corrected with J and the depth
        left as it is, and the step teaches the estimator nothing. None when
        a corner is missing."""
        left = "left_camera"
        if look.target_uv.get(left) is None or look.reference_uv.get(left) is None:
            return None
        J = s.estimate.J
        goal = offset_goal(J, self._approach_offset(s))
        uv = np.asarray(look.target_uv[left], float) - np.asarray(look.reference_uv[left], float)
        u = np.array([uv[0], uv[1], goal[2]])
        s.last_u, s.last_move_m = None, None
        return MoveArm(s.stage, servo_displacement(J, u, goal, self.c.gain, self.c.max_step_m))

    # ---- the servo step -------------------------------------------------
    def _wide_scale(self, s) -> float:
        """How many times more metres a pixel is at the lenses' focal length
        than at the final one, on a wide search's way in (1 otherwise, and at
        the final focal length)."""
        return max(1.0, self.c.final_focal_length_mm / s.focal_mm) if s.wide else 1.0

    def _zoom_trigger_px(self, s) -> float:
        """The error below which an approach stage ends: the law's zoom_trigger_px;
        on a wide search's way in, as many metres as that is at the final
        focal length (fewer pixels at the wider stages), so that the disks
        arrive as close in depth as on the paper's way in."""
        return self.law.zoom_trigger_px / self._wide_scale(s)

    def _approach_offset(self, s) -> np.ndarray:
        """Where the reference corner approaches, relative to the target's, m:
        servo.approach_offset_m above it; on a wide search's way in, as many
        pixels above it as that is at the final focal length (more metres
        at the wider stages), since a stage there ends with larger errors in
        metres, and a depth error shifts the nearer disk sideways across the
        other in one view by half its disparity error."""
        return self._offset_m * self._wide_scale(s)
