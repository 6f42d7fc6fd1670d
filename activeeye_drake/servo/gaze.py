"""The gaze controller that the search and the fixation share: image-based
pan-tilt control of both cameras, with each unit's 2 x 2 image Jacobian
learned from two probing turns."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.protocol import CAMERAS, OUT_OF_VIEW, Action, Fail, Look, LookAgain, TurnHead
from activeeye_drake.servo_math import gaze_jacobian, gaze_step
from activeeye_drake.values import CopiesContainers


@dc.dataclass
class GazeState(CopiesContainers):
    """Where one gaze is: probing pan (0), probing tilt (1), servoing (>= 2)."""

    substep: int = 0
    uv: dict = dc.field(default_factory=dict)          # camera -> last target uv, px
    probe_duv: dict = dc.field(default_factory=dict)   # camera -> the pan probe's change
    G: dict = dc.field(default_factory=dict)           # camera -> 2 x 2 image Jacobian


class GazeController:
    """Brings the target corner to a goal (centred px) in both images: the
    search's (``search_goal_v_px``) or the fixation's (``fixation_goal_v_px``)."""

    def __init__(self, config: ServoConfig, gain: float = 0.9, max_step_rad: float = 0.05):
        self.c = config
        self.probe_rad = config.gaze_probe_rad
        self.gain = gain
        self.max_step_rad = max_step_rad

    def act(self, state: GazeState, look: Look, stage: str) -> Action | None:
        """The next turn of the ``search`` or the ``fixate`` stage, or None when
        the target is where that stage wants it. A target missing from an
        image fails the search (out of view) and makes a fixation look again."""
        missing = [c for c in CAMERAS if look.target_uv[c] is None]
        if missing:
            reasons = ", ".join(sorted({look.target_reason[c] for c in missing}))
            if stage == "search":
                return Fail(f"{OUT_OF_VIEW} ({reasons})")
            return LookAgain(stage, unusable=f"target {reasons}")
        if stage == "search":
            goal, tolerance = self.c.search_goal_v_px, self.c.search_tolerance_px
        else:
            goal, tolerance = self.c.fixation_goal_v_px, self.c.fixation_tolerance_px
        turn = self.step(state, look, np.array([0.0, goal]), tolerance)
        return None if turn is None else TurnHead(stage, turn)

    def step(self, state: GazeState, look: Look, goal: np.ndarray,
             tolerance_px: float) -> dict | None:
        """The turn (camera -> (pan, tilt) rad) to make next, or None when the
        target is within ``tolerance_px`` of ``goal`` in both images. The look
        must see the target in both images."""
        uv = {c: np.asarray(look.target_uv[c], float) for c in CAMERAS}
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
        return {c: gaze_step(state.G[c], uv[c], goal, self.gain, self.max_step_rad)
                for c in CAMERAS}
