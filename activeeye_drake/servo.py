"""The servo supervisor's state machine, as plain Python (no Drake types).

Look-and-move: the supervisor commands a move (arm, pan-tilt or zoom), waits
until the arm has settled (and the zoom has run), asks the cameras for one
stereo pair, and acts on the pseudo-image measured in it. Stages:

    search -> probe -> approach <-> zoom -> [fixate] -> probe -> refine -> final -> done

(the second probe learns J near the target, where the linear model holds).

Every stage has a time-out and every failure ends the trial with a named
reason. Only image measurements, the robot's own joint sensing and its own
commanded moves are used: never the camera's intrinsics, poses or the lens's
focal length.
"""

from __future__ import annotations

import copy
import dataclasses as dc

import numpy as np

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo_math import (broyden_update, condition_number, gaze_jacobian,
                                        gaze_step, jacobian_from_probes, offset_goal,
                                        rescale_for_zoom, servo_displacement, zoom_factor)

DONE, FAILED = "done", "failed"
CAMERAS = ("left_camera", "right_camera")

# Failure reasons.
LOST_TRACK = "lost_track"
ILL_CONDITIONED = "ill_conditioned_jacobian"
NO_PROGRESS = "no_progress"
JOINT_LIMIT = "joint_limit"
OUT_OF_REACH = "target_out_of_reach"
OUT_OF_VIEW = "target_out_of_view"
TIMEOUT = "timeout"


@dc.dataclass
class Look:
    """One stereo pair's measurements, as the supervisor receives them."""

    time_s: float
    # Pseudo-image u (3,) or None with a reason.
    u: np.ndarray | None
    u_reason: str
    # Per camera: the target corner (centred px) or None, and its reason.
    target_uv: dict
    target_reason: dict
    # The target's apparent size in the left image, px (NaN if not measured).
    target_size_px: float
    # Per camera: the reference corner (centred px) or None.
    reference_uv: dict = dc.field(default_factory=dict)


@dc.dataclass
class Memory:
    """Everything the supervisor remembers; lives in its abstract state."""

    p_WE_command: np.ndarray            # commanded flange position, m
    pan_tilt_command: dict              # camera -> (pan, tilt) rad
    focal_command_mm: float
    zoom_plan_mm: list                  # focal lengths still to zoom to
    stage: str = "search"
    substep: int = 0
    reason: str = ""
    stage_started_s: float = 0.0
    pending: str = "look"               # "look", "move" or ""
    pending_since_s: float = 0.0
    zoom_ready_s: float = 0.0
    look_id: int = 0
    looks: int = 0
    invalid_looks: int = 0
    J: np.ndarray | None = None
    last_u: np.ndarray | None = None
    last_move_m: np.ndarray | None = None
    probe_u: list = dc.field(default_factory=list)
    probe_moves: list = dc.field(default_factory=list)
    gaze_uv: dict = dc.field(default_factory=dict)
    gaze_G: dict = dc.field(default_factory=dict)
    gaze_probe_duv: dict = dc.field(default_factory=dict)
    errors_px: list = dc.field(default_factory=list)
    reprobed: bool = False
    fixated: bool = False
    # A probe taken near the target (after fixation, or before refining):
    # far from the target the linear model is only qualitative (section 2.2).
    local_probe: bool = False
    size_before_px: float = float("nan")
    # The calibrated baseline: its calibration samples and projection matrices.
    calibration: list = dc.field(default_factory=list)
    projection: dict = dc.field(default_factory=dict)
    calibration_start_m: np.ndarray | None = None
    baseline_changed: bool = False
    # The focal length the supervisor started at, mm.
    zoom_base_mm: float = 25.0
    baseline_queue: list = dc.field(default_factory=list)
    # Records for the trial's report.
    iterations: int = 0
    zooms: list = dc.field(default_factory=list)       # dicts: from/to mm, k_measured, times
    stage_log: list = dc.field(default_factory=list)   # (stage, start time s)
    jacobian_condition: float = float("nan")
    final_u: np.ndarray | None = None

    @property
    def finished(self) -> bool:
        return self.stage in (DONE, FAILED)

    def __deepcopy__(self, memo) -> "Memory":
        """Drake copies the supervisor's state before every tick (pydrake
        clones a Python value with deepcopy). The servo replaces arrays and
        never writes into one, and changes only lists, dicts and the dicts
        held in lists, so a copy needs new containers, not new arrays."""
        new = copy.copy(self)
        fields = new.__dict__  # the fields, without dataclasses.fields() at every tick
        for name, value in self.__dict__.items():
            if type(value) is list:
                fields[name] = [dict(x) if type(x) is dict else x for x in value]
            elif type(value) is dict:
                fields[name] = dict(value)
        return new


def zoom_plan(initial_mm: float, final_mm: float, step_mm: float) -> list:
    """Focal lengths to zoom through, in steps of at most ``step_mm``."""
    if final_mm <= initial_mm:
        return []
    n = int(np.ceil((final_mm - initial_mm) / step_mm - 1e-9))
    return [float(x) for x in np.linspace(initial_mm, final_mm, n + 1)[1:]]


def new_memory(config: ServoConfig, p_WE: np.ndarray, pan_tilt: dict,
               focal_mm: float) -> Memory:
    memory = Memory(p_WE_command=np.array(p_WE, float),
                    pan_tilt_command={k: np.array(v, float) for k, v in pan_tilt.items()},
                    focal_command_mm=focal_mm, zoom_base_mm=focal_mm,
                    zoom_plan_mm=zoom_plan(focal_mm, config.final_focal_length_mm,
                                           config.zoom_step_mm))
    memory.stage_log.append(("search", 0.0))
    return memory


class ServoLogic:
    """Advances a Memory by one supervisor tick."""

    def __init__(self, config: ServoConfig, zoom_rate_mm_per_s: float):
        self.c = config
        self.zoom_rate = zoom_rate_mm_per_s

    # ---- the tick -------------------------------------------------------
    def tick(self, m: Memory, t: float, look: Look | None, q: np.ndarray, v: np.ndarray,
             q_limits: tuple[np.ndarray, np.ndarray], p_WE_measured: np.ndarray) -> None:
        if m.finished:
            return
        if t - m.stage_started_s > self.c.stage_timeout_s:
            return self._fail(m, t, f"{TIMEOUT} in stage {m.stage}")
        if m.pending == "move":
            if not self._settled(m, t, v, float(np.linalg.norm(p_WE_measured
                                                                - m.p_WE_command))):
                return
            lower, upper = q_limits
            if np.any(q - lower < np.radians(1.0)) or np.any(upper - q < np.radians(1.0)):
                return self._fail(m, t, JOINT_LIMIT)
            if np.linalg.norm(p_WE_measured - m.p_WE_command) > self.c.reach_tolerance_m:
                return self._fail(m, t, OUT_OF_REACH)
            self._request_look(m, t)
            return
        if m.pending == "look":
            if look is None or not look.time_s >= m.pending_since_s:
                if t - m.pending_since_s > self.c.look_timeout_s:
                    return self._fail(m, t, f"{LOST_TRACK}: no new observation")
                return
            m.pending = ""
            m.looks += 1
            if m.looks > self.c.max_looks:
                return self._fail(m, t, f"{TIMEOUT}: more than {self.c.max_looks} looks")
            getattr(self, f"_on_{m.stage}")(m, t, look)

    # ---- stages ---------------------------------------------------------
    @property
    def calibrated(self) -> bool:
        return self.c.controller == "calibrated"

    def _on_search(self, m: Memory, t: float, look: Look) -> None:
        goal = np.array([0.0, self.c.search_goal_v_px])
        self._gaze(m, t, look, goal, self.c.search_tolerance_px,
                   next_stage="calibrate" if self.calibrated else "probe")

    def _on_fixate(self, m: Memory, t: float, look: Look) -> None:
        goal = np.array([0.0, self.c.fixation_goal_v_px])
        self._gaze(m, t, look, goal, self.c.fixation_tolerance_px, next_stage="probe")

    # ---- the calibrated baseline ---------------------------------------
    # search -> calibrate -> servo3d (approach) -> [zoom] -> per condition:
    #   as_calibrated:  calibrate again (if zoomed)        -> servo3d -> final
    #   after_zoom:     (nothing: the 25 mm calibration)    -> servo3d -> final
    #   after_fixation: calibrate again (if zoomed), fixate -> servo3d -> final
    def _baseline_changes(self, m: Memory) -> list:
        zoomed = bool(m.zoom_plan_mm)
        stages = ["baseline_zoom"] if zoomed else []
        if self.c.baseline_condition in ("as_calibrated", "after_fixation") and zoomed:
            stages.append("calibrate")
        if self.c.baseline_condition == "after_fixation":
            stages.append("fixate")
        return stages + ["servo3d"]

    def _next_baseline_stage(self, m: Memory, t: float, look: Look) -> None:
        stage = m.baseline_queue.pop(0) if m.baseline_queue else "servo3d"
        if stage == "calibrate":
            m.calibration, m.calibration_start_m = [], None
        self._enter(m, t, stage, look, then=lambda: getattr(self, f"_on_{stage}")(m, t, look))

    def _on_baseline_zoom(self, m: Memory, t: float, look: Look) -> None:
        if m.substep == 0:
            target = self.c.final_focal_length_mm
            m.zooms.append(dict(from_mm=m.focal_command_mm, to_mm=target,
                                size_before_px=look.target_size_px, start_s=look.time_s))
            m.zoom_plan_mm = []
            m.zoom_ready_s = t + abs(target - m.focal_command_mm) / self.zoom_rate + 0.05
            m.focal_command_mm = target
            m.substep = 1
            m.pending, m.pending_since_s = "move", t
            return
        # The baseline does not use it; the record compares it with the truth.
        m.zooms[-1].update(k_measured=look.target_size_px / m.zooms[-1]["size_before_px"],
                           end_s=look.time_s)
        self._next_baseline_stage(m, t, look)

    def _on_calibrate(self, m: Memory, t: float, look: Look) -> None:
        """Moves the reference corner through the corners of a box at known
        robot positions and fits each camera's projection matrix to its images."""
        from activeeye_drake.servo_math import fit_projection_matrix
        if any(look.reference_uv.get(c) is None for c in CAMERAS):
            return self._lost(m, t, "reference corner not seen while calibrating")
        m.invalid_looks = 0
        if m.calibration_start_m is None:
            m.calibration_start_m = m.p_WE_command.copy()
        m.calibration.append((m.p_WE_command.copy(),
                              {c: np.asarray(look.reference_uv[c]) for c in CAMERAS}))
        # The box shrinks as the lenses zoom, so that it stays in view.
        d = self.c.calibration_cube_m * m.zoom_base_mm / m.focal_command_mm
        # A box from the start towards the head or away, to the right and up:
        # the reference disk lies up and right of its corner, so these moves
        # keep it clear of the target's image; plus the start itself.
        corners = [np.array([x, y, z]) for x in (-d / 2, d / 2) for y in (0.0, d)
                   for z in (0.0, d)]
        if len(m.calibration) <= len(corners):
            goal = m.calibration_start_m + corners[len(m.calibration) - 1]
            return self._move_arm(m, t, goal - m.p_WE_command, learn=False)
        points = np.array([p for p, _ in m.calibration])
        m.projection = {c: fit_projection_matrix(points, np.array([uv[c] for _, uv in
                                                                   m.calibration]))
                        for c in CAMERAS}
        self._next_baseline_stage(m, t, look)

    def _on_servo3d(self, m: Memory, t: float, look: Look) -> None:
        """Servo on the triangulated 3D difference, trusting the calibration."""
        from activeeye_drake.servo_math import triangulate
        if any(look.reference_uv.get(c) is None or look.target_uv.get(c) is None
               for c in CAMERAS):
            return self._lost(m, t, "a corner is not seen")
        m.invalid_looks = 0
        P_l, P_r = m.projection["left_camera"], m.projection["right_camera"]
        T = triangulate(P_l, P_r, look.target_uv["left_camera"], look.target_uv["right_camera"])
        F = triangulate(P_l, P_r, look.reference_uv["left_camera"],
                        look.reference_uv["right_camera"])
        offset = np.array([0.0, 0.0, self.c.approach_offset_m])
        error = (T - F) - offset
        size = float(np.abs(error).max())
        m.errors_px.append(size)
        n = self.c.no_progress_steps
        if len(m.errors_px) > n and min(m.errors_px[-n:]) > 0.9 * min(m.errors_px[:-n]):
            return self._fail(m, t, NO_PROGRESS)
        if size < 0.005 and not m.baseline_changed:
            # Close: what the head does now (zoom, fixate) per the condition.
            m.baseline_changed = True
            m.baseline_queue = self._baseline_changes(m)
            m.errors_px = []
            return self._next_baseline_stage(m, t, look)
        m.iterations += 1
        if size < self.c.converged_m and m.baseline_changed:
            m.stage, m.stage_started_s = "final", t
            m.stage_log.append(("final", t))
            return self._move_arm(m, t, T - F, learn=False)
        step = self.c.gain * error
        length = float(np.linalg.norm(step))
        if length > self.c.max_step_m:
            step *= self.c.max_step_m / length
        self._move_arm(m, t, step, learn=False)

    def _gaze(self, m: Memory, t: float, look: Look, goal: np.ndarray, tolerance: float,
              next_stage: str) -> None:
        """Image-based pan-tilt control of both cameras, with the 2x2 image
        Jacobian of each unit learned from two probing turns."""
        missing = [c for c in CAMERAS if look.target_uv[c] is None]
        if missing:
            reasons = {look.target_reason[c] for c in missing}
            if m.stage == "search":
                return self._fail(m, t, f"{OUT_OF_VIEW} ({', '.join(sorted(reasons))})")
            return self._lost(m, t, f"target {', '.join(sorted(reasons))}")
        uv = {c: np.asarray(look.target_uv[c]) for c in CAMERAS}
        d = self.c.gaze_probe_rad
        if m.substep == 0:
            m.gaze_uv = uv
            return self._turn(m, t, {c: np.array([d, 0.0]) for c in CAMERAS}, substep=1)
        if m.substep == 1:
            m.gaze_probe_duv = {c: uv[c] - m.gaze_uv[c] for c in CAMERAS}
            m.gaze_uv = uv
            return self._turn(m, t, {c: np.array([0.0, d]) for c in CAMERAS}, substep=2)
        if m.substep == 2:
            for c in CAMERAS:
                duv = np.column_stack([m.gaze_probe_duv[c], uv[c] - m.gaze_uv[c]])
                m.gaze_G[c] = gaze_jacobian(duv, d * np.eye(2))
            m.substep = 3
        if all(np.abs(uv[c] - goal).max() <= tolerance for c in CAMERAS):
            if m.stage == "fixate":
                m.fixated = True
                if self.calibrated:
                    return self._next_baseline_stage(m, t, look)
            return self._enter(m, t, next_stage, look)
        steps = {c: gaze_step(m.gaze_G[c], uv[c], goal, gain=0.9, max_step_rad=0.05)
                 for c in CAMERAS}
        self._turn(m, t, steps, substep=3)

    def _on_probe(self, m: Memory, t: float, look: Look) -> None:
        if look.u is None:
            return self._lost(m, t, look.u_reason)
        m.invalid_looks = 0
        m.probe_u.append(np.asarray(look.u))
        if m.substep < 3:
            move = np.zeros(3)
            move[m.substep] = self.c.probe_step_m
            m.probe_moves.append(move)
            m.substep += 1
            return self._move_arm(m, t, move, learn=False)
        du = np.column_stack([b - a for a, b in zip(m.probe_u[:-1], m.probe_u[1:])])
        J = jacobian_from_probes(du, np.column_stack(m.probe_moves))
        m.jacobian_condition = condition_number(J)
        if not m.jacobian_condition <= self.c.max_condition:
            return self._fail(m, t, f"{ILL_CONDITIONED} (condition {m.jacobian_condition:.0f})")
        m.J = J
        m.errors_px = []
        self._enter(m, t, "refine" if m.local_probe else "approach", look,
                    then=lambda: self._servo(m, t, look))

    def _on_approach(self, m: Memory, t: float, look: Look) -> None:
        self._servo(m, t, look)

    def _on_refine(self, m: Memory, t: float, look: Look) -> None:
        self._servo(m, t, look)

    def _on_zoom(self, m: Memory, t: float, look: Look) -> None:
        if look.u is None or not np.isfinite(look.target_size_px):
            return self._lost(m, t, look.u_reason or "target size not measured")
        k = zoom_factor(m.size_before_px, look.target_size_px)
        m.J = rescale_for_zoom(m.J, k)
        m.zooms[-1].update(k_measured=k, size_after_px=look.target_size_px, end_s=look.time_s)
        m.last_u, m.last_move_m, m.errors_px = None, None, []
        self._enter(m, t, "approach", look, then=lambda: self._servo(m, t, look))

    def _on_final(self, m: Memory, t: float, look: Look) -> None:
        # Visual feedback is off: this look only records where the move ended.
        m.final_u = None if look.u is None else np.asarray(look.u)
        self._enter(m, t, DONE, look)

    # ---- the servo step -------------------------------------------------
    def _servo(self, m: Memory, t: float, look: Look) -> None:
        if look.u is None:
            return self._lost(m, t, look.u_reason)
        m.invalid_looks = 0
        u = np.asarray(look.u)
        if m.last_u is not None and m.last_move_m is not None:
            m.J, _ = broyden_update(m.J, m.last_move_m, u - m.last_u, self.c.broyden_min_step_m,
                                    self.c.broyden_max_relative_change)
            m.jacobian_condition = condition_number(m.J)
            if not m.jacobian_condition <= self.c.max_condition:
                return self._fail(m, t, f"{ILL_CONDITIONED} (condition {m.jacobian_condition:.0f})")
        offset = np.array([0.0, 0.0, self.c.approach_offset_m])
        error = u - offset_goal(m.J, offset)
        size = float(np.abs(error).max())
        m.errors_px.append(size)
        n = self.c.no_progress_steps
        if len(m.errors_px) > n and min(m.errors_px[-n:]) > 0.9 * min(m.errors_px[:-n]):
            if m.reprobed:
                return self._fail(m, t, NO_PROGRESS)
            m.reprobed = True  # J has gone stale: learn it afresh
            return self._enter(m, t, "probe", look, then=lambda: self._on_probe(m, t, look))
        if m.stage == "approach" and size < self.c.zoom_trigger_px:
            if m.zoom_plan_mm:
                return self._zoom(m, t, look)
            m.local_probe = True
            if self.c.fixate and not m.fixated:
                # Fixate, then learn J afresh for the turned head, near the target.
                return self._enter(m, t, "fixate", look, then=lambda: self._on_fixate(m, t, look))
            # Learn J afresh near the target before refining.
            return self._enter(m, t, "probe", look, then=lambda: self._on_probe(m, t, look))
        if m.stage == "refine" and size < self.c.converged_px:
            # Visual feedback off: one last move, offset removed.
            m.stage, m.stage_started_s = "final", t
            m.stage_log.append(("final", t))
            m.iterations += 1
            return self._move_arm(m, t, servo_displacement(m.J, u, np.zeros(3), 1.0, 1.0),
                                  learn=False)
        m.iterations += 1
        m.last_u = u
        step = servo_displacement(m.J, u, offset_goal(m.J, offset), self.c.gain,
                                  self.c.max_step_m)
        self._move_arm(m, t, step, learn=True)

    def _zoom(self, m: Memory, t: float, look: Look) -> None:
        target = m.zoom_plan_mm.pop(0)
        m.size_before_px = look.target_size_px
        m.zooms.append(dict(from_mm=m.focal_command_mm, to_mm=target,
                            size_before_px=look.target_size_px, start_s=look.time_s))
        m.zoom_ready_s = t + abs(target - m.focal_command_mm) / self.zoom_rate + 0.05
        m.focal_command_mm = target
        m.stage, m.stage_started_s, m.substep = "zoom", t, 0
        m.stage_log.append(("zoom", t))
        m.pending, m.pending_since_s = "move", t

    # ---- actions --------------------------------------------------------
    def _move_arm(self, m: Memory, t: float, move: np.ndarray, learn: bool) -> None:
        m.p_WE_command = m.p_WE_command + move
        m.last_move_m = np.array(move) if learn else None
        m.pending, m.pending_since_s = "move", t

    def _turn(self, m: Memory, t: float, steps: dict, substep: int) -> None:
        for c in CAMERAS:
            m.pan_tilt_command[c] = m.pan_tilt_command[c] + steps[c]
        m.substep = substep
        m.pending, m.pending_since_s = "move", t

    def _request_look(self, m: Memory, t: float) -> None:
        m.look_id += 1
        m.pending, m.pending_since_s = "look", t

    def _settled(self, m: Memory, t: float, v: np.ndarray, position_error_m: float) -> bool:
        """The arm has settled: slow, and at its commanded position (by its
        own joint sensing) or stopped short of it for ``settle_wait_s``, when
        the reach check decides. A look taken while the arm still creeps
        towards its command sees it short of where the servo thinks it is,
        and the next move (the final one too) overshoots by that much."""
        if t - m.pending_since_s < self.c.min_settle_s or t < m.zoom_ready_s:
            return False
        if float(np.abs(v).max()) >= self.c.settle_speed_rad_s:
            return False
        return (position_error_m < self.c.settle_position_m
                or t - m.pending_since_s >= self.c.settle_wait_s)

    def _enter(self, m: Memory, t: float, stage: str, look: Look, then=None) -> None:
        m.stage, m.stage_started_s, m.substep = stage, t, 0
        m.stage_log.append((stage, t))
        if stage == "probe":
            m.probe_u, m.probe_moves, m.last_u, m.last_move_m = [], [], None, None
        if then is not None:
            then()
        elif stage not in (DONE, FAILED) and m.pending == "":
            self._request_look(m, t)

    def _lost(self, m: Memory, t: float, why: str) -> None:
        m.invalid_looks += 1
        if m.invalid_looks >= self.c.lost_track_looks:
            return self._fail(m, t, f"{LOST_TRACK} ({why})")
        self._request_look(m, t)

    def _fail(self, m: Memory, t: float, reason: str) -> None:
        m.reason = reason
        m.stage, m.stage_started_s = FAILED, t
        m.stage_log.append((FAILED, t))
        m.pending = ""
