"""The gaze controller that the search and the fixation share: image-based
pan-tilt control of both cameras, with each unit's 2 x 2 image Jacobian
learned from two probing turns, and learned again when the gaze stops
getting closer to its goal (a probe's look that was an outlier leaves a
Jacobian under which the gaze oscillates)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.protocol import CAMERAS, OUT_OF_VIEW, Action, Fail, Look, LookAgain, TurnHead
from activeeye_drake.servo_math import gaze_jacobian, gaze_step, stalled
from activeeye_drake.values import CopiesContainers


@dc.dataclass
class GazeState(CopiesContainers):
    """Where one gaze is: probing pan (0), probing tilt (1), servoing (>= 2)."""

    substep: int = 0
    uv: dict = dc.field(default_factory=dict)          # camera -> last target uv, px
    probe_duv: dict = dc.field(default_factory=dict)   # camera -> the pan probe's change
    G: dict = dc.field(default_factory=dict)           # camera -> 2 x 2 image Jacobian
    errors_px: list = dc.field(default_factory=list)   # the gazed point's error, per step
    reprobes: int = 0                                  # times G was learned again


def target_out_of_view(look: Look) -> Fail:
    """The search's failure when the target is missing from an image, with why."""
    reasons = ", ".join(sorted({look.target_reason[c] for c in CAMERAS
                                if look.target_uv[c] is None}))
    return Fail(OUT_OF_VIEW, reasons)


def target_point(look: Look, camera: str) -> np.ndarray:
    return np.asarray(look.target_uv[camera], float)


def pair_point(look: Look, camera: str) -> np.ndarray:
    """The two corners' mean u and the lower one's v (image v points down)."""
    t, f = np.asarray(look.target_uv[camera], float), np.asarray(look.reference_uv[camera], float)
    return np.array([0.5 * (t[0] + f[0]), max(t[1], f[1])])


def pair_centre(look: Look, camera: str) -> np.ndarray:
    return 0.5 * (np.asarray(look.target_uv[camera], float)
                  + np.asarray(look.reference_uv[camera], float))


class GazeController:
    """Brings the target corner to a goal (centred px) in both images: the
    search's (``search_goal_v_px``) or the fixation's (``fixation_goal_v_px``)."""

    # How many times one gaze may learn its image Jacobians again after
    # servo.no_progress_steps steps without 10 % progress.
    MAX_REPROBES = 3

    def __init__(self, config: ServoConfig, gain: float = 0.9, max_step_rad: float = 0.05):
        self.c = config
        self.probe_rad = config.gaze_probe_rad
        self.gain = gain
        self.max_step_rad = max_step_rad

    def act(self, state: GazeState, look: Look, stage: str,
            goal_v_px: float | None = None) -> Action | None:
        """The next turn of the ``search`` or the ``fixate`` stage, or None when
        the target is where that stage wants it (``goal_v_px`` instead of the
        stage's goal, if given). A target missing from an image fails the
        search (out of view) and makes a fixation look again."""
        missing = [c for c in CAMERAS if look.target_uv[c] is None]
        if missing:
            if stage == "search":
                return target_out_of_view(look)
            reasons = ", ".join(sorted({look.target_reason[c] for c in missing}))
            return LookAgain(stage, unusable=f"target {reasons}")
        if stage == "search":
            goal, tolerance = self.c.search_goal_v_px, self.c.search_tolerance_px
        else:
            goal, tolerance = self.c.fixation_goal_v_px, self.c.fixation_tolerance_px
        goal = goal if goal_v_px is None else goal_v_px
        turn = self.step(state, look, np.array([0.0, goal]), tolerance)
        return None if turn is None else TurnHead(stage, turn)

    def to_pair(self, state: GazeState, look: Look, stage: str, margin_px: float,
                half_height_px: float) -> Action | None:
        """Like the search's gaze, for both corners. Their pair point (the
        mean u, the lower corner's v) goes to the search's goal, so that both
        lie on one side of the principal-point row, where eq. (1)'s ratios
        are well-conditioned, as the reference approaches; a pair too tall
        for that (its upper corner would come within ``margin_px`` of the
        image's top) is centred instead. Needs both corners in both images
        (else looks again)."""
        missing = [c for c in CAMERAS
                   if look.target_uv[c] is None or look.reference_uv.get(c) is None]
        if missing:
            return LookAgain(stage, unusable=f"a corner is missing in {', '.join(missing)}")
        room_px = self.c.search_goal_v_px + half_height_px - margin_px  # above the goal
        tall = any(abs(look.target_uv[c][1] - look.reference_uv[c][1]) > room_px
                   for c in CAMERAS)
        if tall:
            goal, point = np.zeros(2), pair_centre
        else:
            goal, point = np.array([0.0, self.c.search_goal_v_px]), pair_point
        turn = self.step(state, look, goal, self.c.search_tolerance_px, point)
        return None if turn is None else TurnHead(stage, turn)

    def step(self, state: GazeState, look: Look, goal: np.ndarray,
             tolerance_px: float, point=None) -> dict | None:
        """The turn (camera -> (pan, tilt) rad) to make next, or None when the
        gazed point (``point(look, camera)``, by default the target corner) is
        within ``tolerance_px`` of ``goal`` in both images. The look must see
        that point in both images."""
        point = point or target_point
        uv = {c: point(look, c) for c in CAMERAS}
        d = self.probe_rad
        if state.substep == 0:
            state.uv, state.substep = uv, 1
            return {c: np.array([d, 0.0]) for c in CAMERAS}
        if state.substep == 1:
            state.probe_duv = {c: uv[c] - state.uv[c] for c in CAMERAS}
            state.uv, state.substep = uv, 2
            return {c: np.array([0.0, d]) for c in CAMERAS}
        if state.substep == 2:
            for c in CAMERAS:
                duv = np.column_stack([state.probe_duv[c], uv[c] - state.uv[c]])
                state.G[c] = gaze_jacobian(duv, d * np.eye(2))
            state.substep = 3
        if all(np.abs(uv[c] - goal).max() <= tolerance_px for c in CAMERAS):
            return None
        state.errors_px.append(max(float(np.abs(uv[c] - goal).max()) for c in CAMERAS))
        if (stalled(state.errors_px, self.c.no_progress_steps)
                and state.reprobes < self.MAX_REPROBES):
            # No progress under this G: learn it again, from here.
            state.reprobes += 1
            state.errors_px, state.uv, state.substep = [], uv, 1
            return {c: np.array([d, 0.0]) for c in CAMERAS}
        return {c: gaze_step(state.G[c], uv[c], goal, self.gain, self.max_step_rad)
                for c in CAMERAS}
