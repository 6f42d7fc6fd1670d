"""The kinematic fidelity level (``sensor.fidelity: kinematic``): the trial
Diagram's servo, estimator, cameras and trackers (projected observations,
the same error model), with an ideal arm, head and lenses, simulated from
one event to the next.

Nothing is integrated. The rig's MultibodyPlant is used for kinematics only:
:class:`KinematicRunner` writes the ideal motion into its state (joint
angles and rates along ``ideal_motion``'s profiles, the lenses along their
rate) at each instant where a system has work, and the plant's pose outputs
give SceneGraph, the cameras and the contact check their geometry. The
systems' own update handlers run there as forced events, in the order the
periodic schedule of the other levels would run them (the cameras before
the trackers before the supervisor), on the same time grids (a capture at
a frame time, a tracker's observation its delay later, the supervisor at its
ticks, the estimator half a tick after them): what the runner leaves out is
every instant at which none of them would change anything. The supervisor's
:meth:`~activeeye_drake.servo.executor.LookAndMoveExecutor.waits_until_s`
says how long it waits; the cameras, trackers and estimator have work when
their input has news.

Against the projected level, what differs is the arm: it stands exactly at
its command when its move ends (no PD servo ringing, no creep inside the
settle rule, no gravity sag), its move starts at the tick that commands it
and lasts the profile's time, and it goes straight to the joint angles
nearest its start that reach the command (differential IK's nullspace drift
towards the nominal posture is absent). Contact is checked at every tick of
a move, as the supervisor checks it at the other levels. ``trial.head_turn``
turns its unit at the tick it would at the other levels. Not at this level:
video, images and Meshcat (nothing is rendered) and ``run_trial``'s ``during``.
"""

from __future__ import annotations

import math

import numpy as np

from activeeye_drake.rig.arm_effects import IdealArmEffects, flange_translational_jacobian
from activeeye_drake.fidelity.ideal_motion import arm_move, pan_tilt_move, solve_flange_pose
from activeeye_drake.fidelity.joint_profile import JointProfile
from activeeye_drake.rig.scene import CAMERA_NAMES
from activeeye_drake.rig.task_contact import displacement_bound_m

# Times closer than this are one instant, s.
SAME_INSTANT_S = 1e-9


def next_on_grid(after_s: float, period_s: float, offset_s: float) -> float:
    """The first instant ``offset + k period`` (k = 0, 1, ...) strictly after
    ``after_s`` (inf after inf)."""
    if not after_s < math.inf:
        return math.inf
    if after_s < offset_s:
        return offset_s
    k = math.ceil((after_s - offset_s) / period_s)
    t = offset_s + k * period_s
    return t if t > after_s + SAME_INSTANT_S else offset_s + (k + 1) * period_s


class _Move:
    """A joint-space move of some joints of the plant, from ``start_s``."""

    def __init__(self, profile: JointProfile, start_s: float):
        self.profile, self.start_s = profile, start_s
        self.posed_at_end = False   # the plant holds its end pose

    @classmethod
    def standing(cls, q: np.ndarray) -> "_Move":
        """Joints held at ``q`` (a move of no length)."""
        return cls(JointProfile(q, q, 0.0, 0.0, 0.0, 0.0), 0.0)

    @property
    def end_s(self) -> float:
        return self.start_s + self.profile.duration_s

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.profile.at(t - self.start_s)


class KinematicRunner:
    """Runs one trial built at the kinematic level (see the module's
    docstring) to its end. Build one per trial run."""

    def __init__(self, trial, seed: int = 0):
        """``seed``: the trial's, which the arm effects' draws need."""
        rig, scenario = trial.rig, trial.scenario
        self.trial = trial
        self.seed = int(seed)
        self.effects_config = scenario.arm_effects if scenario.arm_effects.any else None
        self.effects = None
        self.plant, self.models = rig.plant, rig.models
        self.supervisor, self.estimator = trial.supervisor, trial.jacobian_estimator
        self.cameras, self.trackers, self.lenses = rig.cameras, rig.trackers, rig.lenses
        self.capture_log = trial.capture_log
        self.tick_s = scenario.servo.tick_s
        self.frame_s = scenario.sensor.frame_period_s
        self.delay_s = scenario.perception.tracker_delay_s
        self.latency_s = scenario.perception.latency_frames * self.frame_s
        control = trial.control_plant
        self.control_plant, self.control_context = control, control.CreateDefaultContext()
        arm = trial.arm_model
        self.flange = control.GetFrameByName(arm.flange_frame)
        self.q_limits = trial.q_limits
        self.arm_v_max = arm.velocity_limits
        self.arm_a_max = arm.acceleration_limits
        # No point of the reference disk lies further than this from any of
        # the arm's joint axes, m (rig.arms.ShippedArm.lever_bound_m): a move
        # that turns the joints by dq moves no point of the disk further
        # than this times sum |dq|.
        self.lever_bound_m = arm.lever_bound_m
        self.pan_tilt_limits = {}
        for camera in CAMERA_NAMES:
            joints = [self.plant.GetJointByName(name, self.models.pan_tilt[camera])
                      for name in ("pan", "tilt")]
            self.pan_tilt_limits[camera] = tuple(
                np.array([getattr(j, limit)()[0] for j in joints])
                for limit in ("position_lower_limits", "position_upper_limits",
                              "velocity_upper_limits"))
        self.head_turn = trial.head_turn
        # The task bodies' own proximity world (diagram._add_contact_monitor),
        # when contact is detected rather than felt.
        self.contact_world = (None if scenario.collision_geometry
                              else rig.diagram.GetSubsystemByName("contact_world"))
        self.reference_disk = self.plant.GetBodyByName("reference_disk")
        # How far from its origin the reference disk's geometry reaches, m.
        self.reference_radius_m = (
            None if self.contact_world is None
            else rig.diagram.GetSubsystemByName("task_body_twins").radius_m["reference_disk"])
        self.ports = dict(
            frame={c: s.GetOutputPort("frame") for c, s in self.cameras.items()},
            observation={c: s.GetOutputPort("observation") for c, s in self.trackers.items()},
            pan_tilt={c: self.supervisor.GetOutputPort(f"{c}.pan_tilt_command")
                      for c in CAMERA_NAMES},
            flange=self.supervisor.GetOutputPort("X_WE_desired"),
            focal=self.supervisor.GetOutputPort("focal_length_command_mm"),
            contact=rig.diagram.GetOutputPort("contact"),
            turned=None if trial.head_turn is None
            else trial.head_turn.GetOutputPort("pan_tilt_command"))
        # A moving target (scenario.target_motion): its stage says where it
        # stands, and the ground truth's log samples the task on its grid.
        self.target_stage = rig.target_stage
        self.continuous = scenario.servo.continuous
        self.target_body = self.plant.GetBodyByName("target_disk")
        self.ground_truth_log = rig.ground_truth_log
        self.timing = trial.timing
        # Each arm move of the run: (start s, the flange command, the move).
        self.arm_moves: list[tuple[float, np.ndarray, JointProfile]] = []

    # ---- the run --------------------------------------------------------
    def run(self, root, end_s: float, after_learning=None) -> float:
        """Advances ``root`` (the trial's Context, set up) until the
        supervisor ends the trial (``servo.rest_s`` after its end) or
        ``end_s``; returns the time reached. ``after_learning(root)`` is
        called after each update of the Jacobian estimator."""
        self._contexts(root)
        m = self._memory()
        # The run's own state: the motions under way, and what each system
        # last saw, so that none is woken twice for the same news.
        positions = lambda instance: self.plant.GetPositions(  # noqa: E731
            self.plant_context, instance)
        self.arm = _Move.standing(positions(self.models.arm))
        if self.effects_config is not None:
            c = self.effects_config
            self.effects = IdealArmEffects(
                c.repeatability_mm, c.joint_offset_deg, c.backlash_deg, self.seed,
                self.arm.profile.q_start, lambda q: flange_translational_jacobian(
                    self.control_plant, self.control_context, self.flange, q))
        self.heads = {c: _Move.standing(positions(self.models.pan_tilt[c]))
                      for c in CAMERA_NAMES}
        self.lens_end_s = 0.0
        self.stopped_short_m = 0.0
        self.contact_s = math.inf
        self.look_id, self.request_s = m.look_id, -math.inf
        self.learning, self.learning_s = m.learning.number, -math.inf
        self.captured = {c: None for c in CAMERA_NAMES}   # the request each camera tried
        self.tracked = {c: None for c in CAMERA_NAMES}    # the frame time each tracker tried
        self.delivered_s = {c: -math.inf for c in CAMERA_NAMES}  # when each tracker last ran
        self.answered_s = -math.inf
        self.last_supervisor_s = 0.0
        self.commands = self._commands()
        t = 0.0
        first = True
        while True:
            due = self._due(t, first)
            first = False
            t_next = min(due.values())
            if self._memory().finished and due["end"] <= t_next:
                return self._move_world(root, min(due["end"], end_s))
            if t_next > end_s:
                return self._move_world(root, end_s)
            self._move_world(root, t_next)
            t = t_next
            for camera in CAMERA_NAMES:
                if due[camera] == t:
                    self.captured[camera] = self.look_id
                    self.cameras[camera].ExecuteForcedEvents(self.camera_contexts[camera],
                                                             publish=False)
            for camera in CAMERA_NAMES:
                if due[camera + ".tracker"] == t:
                    self.tracked[camera], self.delivered_s[camera] = self._frame(camera).time_s, t
                    self.trackers[camera].ExecuteForcedEvents(self.tracker_contexts[camera],
                                                              publish=False)
                    if camera == CAMERA_NAMES[0]:
                        self.capture_log.ExecuteForcedEvents(self.capture_log_context,
                                                             publish=False)
            if due["head_turn"] == t:
                # Before the supervisor's tick, as at the other levels: both
                # tick together and the turn reads the memory from before it.
                self.head_turn.ExecuteForcedEvents(self.head_turn_context, publish=False)
                self._take_commands(root, t)
            if due["supervisor"] == t:
                self.supervisor.TickInPlace(self.supervisor_context)
                self.last_supervisor_s = t
                if t >= self.contact_s:
                    # Told of the contact: it ended the trial, or is the
                    # goal's own (executor.Memory.final_contact) and the
                    # move goes on.
                    self.contact_s = math.inf
                self._take_commands(root, t)
            if abs(due["ground_truth"] - t) <= SAME_INSTANT_S:
                # (On its own grid, which meets the others' within rounding.)
                self.ground_truth_log.ExecuteForcedEvents(self.ground_truth_log_context,
                                                          publish=False)
            if due["estimator"] == t:
                self.estimator.ExecuteForcedEvents(self.estimator_context, publish=False)
                self.answered_s = t
                if after_learning is not None:
                    after_learning(root)

    def _contexts(self, root) -> None:
        mine = lambda system: system.GetMyMutableContextFromRoot(root)  # noqa: E731
        self.plant_context = mine(self.plant)
        self.camera_contexts = {c: mine(s) for c, s in self.cameras.items()}
        self.tracker_contexts = {c: mine(s) for c, s in self.trackers.items()}
        self.lens_contexts = {c: mine(s) for c, s in self.lenses.items()}
        self.supervisor_context = mine(self.supervisor)
        self.estimator_context = mine(self.estimator)
        self.capture_log_context = mine(self.capture_log)
        self.encoder_context = (None if self.trial.arm_encoders is None
                                else mine(self.trial.arm_encoders))
        self.head_turn_context = None if self.head_turn is None else mine(self.head_turn)
        self.target_stage_context = (None if self.target_stage is None
                                     else mine(self.target_stage))
        self.ground_truth_log_context = (None if self.ground_truth_log is None
                                         else mine(self.ground_truth_log))
        self.root = root

    def _memory(self):
        return self.supervisor.memory(self.supervisor_context)

    def _frame(self, camera: str):
        return self.ports["frame"][camera].Eval(self.camera_contexts[camera])

    def _observation(self, camera: str):
        return self.ports["observation"][camera].Eval(self.tracker_contexts[camera])

    # ---- when each system next has work ----------------------------------
    def _due(self, t: float, first: bool) -> dict[str, float]:
        """The next instant each system has work (inf: none in view), all
        after ``t`` (at ``t`` too on the first call, where the cameras'
        first capture falls)."""
        m = self._memory()
        after = t - 1e3 * SAME_INSTANT_S if first else t
        due = {}
        for camera in CAMERA_NAMES:
            frame = self._frame(camera)
            news = m.look_id != frame.request and self.captured[camera] != m.look_id
            due[camera] = (next_on_grid(max(self.request_s, after), self.frame_s, 0.0)
                           if news else math.inf)
            tracker_due = math.inf
            if frame.captured and self.tracked[camera] != frame.time_s:
                tracker_due = next_on_grid(
                    max(frame.time_s + self.latency_s - SAME_INSTANT_S, after),
                    self.frame_s, self.delay_s)
            due[camera + ".tracker"] = tracker_due
        due["head_turn"] = self._head_turn_due(m, t)
        due["ground_truth"] = (math.inf if self.ground_truth_log is None
                               else next_on_grid(after, self.ground_truth_log.period_s, 0.0))
        model = self.estimator.model(self.estimator_context)
        due["estimator"] = (next_on_grid(max(self.learning_s, t), self.tick_s, 0.5 * self.tick_s)
                            if m.learning.number > model.learned else math.inf)
        if m.finished:
            due["supervisor"] = math.inf
            due["end"] = next_on_grid(
                self.supervisor.executor.waits_until_s(m, 0, 0, 0, 0), self.tick_s, self.tick_s)
            return due
        due["end"] = math.inf
        motion_end = max(self.arm.end_s, self.lens_end_s,
                         *(move.end_s for move in self.heads.values()))
        until = self.supervisor.executor.waits_until_s(
            m, motion_end, self.stopped_short_m, self._look_delivered_s(m),
            self.answered_s if model.learned >= m.learning.number else math.inf)
        until = min(until, self.contact_s - SAME_INSTANT_S)
        if self.target_stage is not None or self.continuous:
            # A moving target can touch the reference disk however the arm
            # stands: the supervisor checks contact at every tick, as at the
            # other levels; a continuous servo reads the arm at every tick.
            until = t
        due["supervisor"] = next_on_grid(max(until, self.last_supervisor_s, after),
                                         self.tick_s, self.tick_s)
        return due

    def _head_turn_due(self, m, t: float) -> float:
        """The tick at which trial.head_turn turns its unit (inf if it has,
        or the servo is not in one of its stages)."""
        turn = self.head_turn
        if (turn is None or np.isfinite(turn.turned_at_s(self.head_turn_context))
                or m.stage not in turn.config.stages):
            return math.inf
        return next_on_grid(max(m.stage_started_s + turn.config.after_s - SAME_INSTANT_S,
                                m.stage_started_s, t), self.tick_s, self.tick_s)

    def _look_delivered_s(self, m) -> float:
        """When both trackers delivered an observation of a frame taken
        after the pending look's request (inf while one has not)."""
        times = []
        for camera in CAMERA_NAMES:
            observation = self._observation(camera)
            if not observation.time_s >= m.pending_since_s:
                return math.inf
            times.append(self.delivered_s[camera])
        return max(times)

    # ---- the ideal world -------------------------------------------------
    def _move_world(self, root, t: float) -> float:
        """Puts the arm, the pan-tilt units and the lenses where their
        motions have them at ``t`` and sets the time."""
        with self.timing.part("physics"):
            dt = t - root.get_time()
            for move, instance in ((self.arm, self.models.arm),
                                   *((self.heads[c], self.models.pan_tilt[c])
                                     for c in CAMERA_NAMES)):
                # A move already written at its end stands there.
                if move.posed_at_end:
                    continue
                q, v = move.at(t)
                if move is self.arm and self.effects is not None:
                    # The encoders read the controller's joints; the arm stands elsewhere.
                    self.trial.arm_encoders.Set(self.encoder_context, q, v)
                    q = self.effects.joints(q)
                self.plant.SetPositions(self.plant_context, instance, q)
                self.plant.SetVelocities(self.plant_context, instance, v)
                move.posed_at_end = t >= move.end_s
            if self.target_stage is not None:
                self.plant.SetFreeBodyPose(
                    self.plant_context, self.target_body,
                    self.target_stage.pose_at(self.target_stage_context, t))
            if dt > 0 and root.get_time() < self.lens_end_s:
                left = [lens.Advance(self.lens_contexts[c], dt) for c, lens in self.lenses.items()]
                self.lens_end_s = t + max(left)
            root.SetTime(t)
        return t

    def _commands(self):
        """The flange position, pan-tilt and focal length commands (a turned
        unit's through trial.head_turn)."""
        ports, c = self.ports, self.supervisor_context
        pan_tilt = {camera: ports["pan_tilt"][camera].Eval(c).copy() for camera in CAMERA_NAMES}
        if self.head_turn is not None:
            pan_tilt[self.head_turn.config.camera] = ports["turned"].Eval(
                self.head_turn_context).copy()
        return (ports["flange"].Eval(c).translation().copy(), pan_tilt,
                float(ports["focal"].Eval(c)[0]))

    def _take_commands(self, root, t: float) -> None:
        """Takes up what an update at ``t`` changed: a new look request,
        learning step, arm or head command (the lenses read theirs from
        their input port)."""
        m = self._memory()
        if m.look_id != self.look_id:
            self.look_id, self.request_s = m.look_id, t
        if m.learning.number != self.learning:
            self.learning, self.learning_s = m.learning.number, t
        p_WE, pan_tilt, focal = self._commands()
        old_p, old_pan_tilt, old_focal = self.commands
        self.commands = (p_WE, pan_tilt, focal)
        with self.timing.part("physics"):
            if not np.array_equal(p_WE, old_p):
                self._start_arm_move(root, t)
            for camera in CAMERA_NAMES:
                if not np.array_equal(pan_tilt[camera], old_pan_tilt[camera]):
                    q_now, _ = self.heads[camera].at(t)
                    lower, upper, v_max = self.pan_tilt_limits[camera]
                    self.heads[camera] = _Move(
                        pan_tilt_move(q_now, pan_tilt[camera], lower, upper, v_max), t)
            if focal != old_focal:
                self.lens_end_s = t + max(lens.Advance(self.lens_contexts[c], 0.0)
                                          for c, lens in self.lenses.items())

    def _start_arm_move(self, root, t: float) -> None:
        """The arm's move to the supervisor's flange command, from where it
        is at ``t``; and the first tick of it at which the disks touch."""
        X_WE = self.ports["flange"].Eval(self.supervisor_context)
        q_now, _ = self.arm.at(t)
        q_goal = solve_flange_pose(self.control_plant, self.control_context, self.flange,
                                   X_WE, q_now, *self.q_limits)
        reached = self.flange.CalcPoseInWorld(self.control_context).translation()
        self.stopped_short_m = float(np.linalg.norm(reached - X_WE.translation()))
        if self.effects is not None:
            self.effects.command(X_WE.translation())
        self.arm = _Move(arm_move(q_now, q_goal, self.arm_v_max, self.arm_a_max), t)
        self.arm_moves.append((t, X_WE.translation().copy(), self.arm.profile))
        self.contact_s = self._first_contact_s(root, t)

    def _closest_m(self, root) -> float:
        """How near the reference disk comes to the other task bodies now,
        where the arm's move could bring them together: inf where they are
        further apart than it can sweep them, 0 where the rig's own
        SceneGraph is the contact world (every tick is queried). No point of
        the disk goes further than the arm's lever bound times the joints' total
        turn."""
        if self.contact_world is None:
            return 0.0
        profile = self.arm.profile
        sweep_m = self.lever_bound_m * float(np.abs(profile.q_end - profile.q_start).sum())
        query = self.contact_world.get_query_output_port().Eval(
            self.contact_world.GetMyContextFromRoot(root))
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance=sweep_m)
        return min((pair.distance for pair in pairs), default=math.inf)

    def _first_contact_s(self, root, t: float) -> float:
        """The first tick of the arm's move (after ``t``) at which the task's
        bodies touch (inf if none); the plant is left as it was at ``t``.

        Conservative advancement: a tick at which the reference disk has
        moved less than the disks' distance where it was last measured
        (``task_contact.displacement_bound_m`` of its pose, from the forward
        kinematics) cannot touch and is not queried; at the others the
        distance is measured again, and where it is not positive the contact
        is queried as at the other levels."""
        contact = self.ports["contact"]
        rig_context = self.trial.rig.diagram.GetMyContextFromRoot(root)
        closest_m = self._closest_m(root)
        X_W_measured = self.plant.EvalBodyPoseInWorld(self.plant_context, self.reference_disk)
        found, tick = math.inf, next_on_grid(t, self.tick_s, self.tick_s)
        while closest_m < math.inf and tick <= self.arm.end_s + self.tick_s:
            q, _ = self.arm.at(tick)
            if self.effects is not None:
                q = self.effects.joints(q, commit=False)
            self.plant.SetPositions(self.plant_context, self.models.arm, q)
            tick += self.tick_s
            if closest_m > 0.0:
                X_W_now = self.plant.EvalBodyPoseInWorld(self.plant_context, self.reference_disk)
                if displacement_bound_m(X_W_measured, X_W_now,
                                        self.reference_radius_m) < closest_m:
                    continue
                closest_m, X_W_measured = self._closest_m(root), X_W_now
                if closest_m > 0.0:
                    continue
            if contact.Eval(rig_context):
                found = tick - self.tick_s
                break
        q, v = self.arm.at(t)
        if self.effects is not None:
            q = self.effects.joints(q, commit=False)
        self.plant.SetPositions(self.plant_context, self.models.arm, q)
        return found
