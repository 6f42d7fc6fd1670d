"""The trial's Diagram, wired from a Scenario as an ordered list of steps
(``TRIAL_STEPS``, as Drake's hardware_sim applies its drivers): the rig
(``activeeye_drake.rig_diagram``), the arm's driver (the motion's), the
supervisor with the control law, the Jacobian estimator, the capture log, the
arm's and the head's wiring, a turn behind the method's back, a look recorder.
The level is decided once, here, and carried on the Trial.
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (DifferentialInverseKinematicsIntegrator,
                                                  DifferentialInverseKinematicsParameters)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder

from activeeye_drake.fidelity.ideal_motion import ARM_LIMIT_SHARE
from activeeye_drake.fidelity.levels import Level, level_of
from activeeye_drake.motions import ArmWiring, Motion
from activeeye_drake.observations import Observations
from activeeye_drake.scenario import Scenario
from activeeye_drake.rig.arms import ArmModel, make_arm_control_plant, servo_joint_limits
from activeeye_drake.referee.ground_truth import project_world_point
from activeeye_drake.rig.scene import CAMERA_NAMES
from activeeye_drake.servo import Controller, Memory, make_controller, new_memory
from activeeye_drake.servo.look_validation import ValidationLimits
from activeeye_drake.systems.arm_effects import ArmEffects, EncoderReadout
from activeeye_drake.systems.capture_log import CaptureLog
from activeeye_drake.systems.head_turn import HeadTurn
from activeeye_drake.systems.jacobian_estimator import JacobianEstimatorSystem
from activeeye_drake.systems.look_recorder import LookRecorder
from activeeye_drake.systems.supervisor import ServoSupervisor
from activeeye_drake.timing import TimeAccount
from activeeye_drake.rig_diagram import Rig, build_rig

# ---- the trial: the rig with the servo closed around it -------------------


@dc.dataclass
class Trial:
    """The trial Diagram (the rig, differential IK, the supervisor) and handles."""

    diagram: Diagram
    rig: Rig
    supervisor: ServoSupervisor
    diff_ik: DifferentialInverseKinematicsIntegrator
    control_plant: MultibodyPlant
    capture_log: CaptureLog
    scenario: Scenario
    # Where each trial's wall time goes (reset by run_trial).
    timing: TimeAccount
    # The level it was built at (levels.level_of, decided once here), the
    # motion that level's trials run with (how run_trial advances it) and
    # what its trackers see.
    level: Level
    motion: Motion
    observations: Observations
    # The control law the supervisor's executor runs.
    controller: Controller
    # The turn behind the method's back (None unless trial.head_turn is set).
    head_turn: HeadTurn | None = None
    # One video frame per look (None unless built with video=True).
    look_recorder: LookRecorder | None = None
    # Learns J from what the supervisor sends it.
    jacobian_estimator: JacobianEstimatorSystem | None = None
    # The arm (its joints, start, flange: rig/arms.py).
    arm_model: ArmModel | None = None
    # The joint bounds the servo keeps the arm inside (servo_joint_limits).
    q_limits: tuple[np.ndarray, np.ndarray] | None = None
    # The reference corner's and disk's poses in the flange frame (fixed by
    # the models; the start's IK needs them).
    reference_in_flange: tuple[RigidTransform, RigidTransform] | None = None
    # Between the servo and the joints on dynamic motion, where the scenario
    # has arm effects (None otherwise).
    arm_effects: ArmEffects | None = None
    # On ideal motion with arm effects: what the encoders read, set by the runner.
    arm_encoders: EncoderReadout | None = None


@dc.dataclass
class TrialParts:
    """The trial as its steps build it: the rig and what closes the servo
    around it (None until a step has added it)."""

    scenario: Scenario
    level: Level
    timing: TimeAccount
    meshcat: Meshcat | None
    video: bool
    # How the arm and head move: the rig's (None until it is built).
    motion: Motion | None = None
    builder: DiagramBuilder = dc.field(default_factory=DiagramBuilder)
    rig: Rig | None = None
    # The arm's model the servo plans with (differential IK, the start's IK).
    control_plant: MultibodyPlant | None = None
    q0: np.ndarray | None = None
    q_limits: tuple | None = None
    diff_ik: DifferentialInverseKinematicsIntegrator | None = None
    estimator: typing.Any = None
    controller: Controller | None = None
    supervisor: ServoSupervisor | None = None
    jacobian_estimator: JacobianEstimatorSystem | None = None
    capture_log: CaptureLog | None = None
    arm: ArmWiring | None = None
    head_turn: HeadTurn | None = None
    look_recorder: LookRecorder | None = None


def _add_the_rig(p: TrialParts) -> None:
    """The rig at the trial's level; its motion is the trial's."""
    p.rig = build_rig(p.scenario, meshcat=p.meshcat, timing=p.timing, level=p.level)
    p.motion = p.rig.motion
    p.builder.AddNamedSystem("rig", p.rig.diagram)


def _add_arm_driver(p: TrialParts) -> None:
    """The arm's control model, the joint bounds the servo keeps, and what
    turns the flange command into joint commands (the motion's:
    differential IK on dynamic motion)."""
    scenario = p.scenario
    arm = p.rig.models.arm_model
    p.control_plant = make_arm_control_plant(scenario.arm, arm)
    parameters = DifferentialInverseKinematicsParameters(p.control_plant.num_positions(),
                                                         p.control_plant.num_velocities())
    p.q_limits = servo_joint_limits(arm, scenario.servo)
    parameters.set_joint_position_limits(p.q_limits)
    parameters.set_joint_velocity_limits(
        (ARM_LIMIT_SHARE * p.control_plant.GetVelocityLowerLimits(),
         ARM_LIMIT_SHARE * p.control_plant.GetVelocityUpperLimits()))
    p.diff_ik = p.motion.add_arm_driver(p.builder, p.control_plant,
                                        p.control_plant.GetFrameByName(arm.flange_frame),
                                        parameters)
    p.q0 = arm.q0.copy()
    # Drake's integrator copies its parameters when it is made: the nominal
    # pose and the centering gain set here do not reach it (its parameters
    # keep zeros), so arm.joint_centering_gain_per_s has no effect. Every
    # published record was made so; setting them before the integrator is
    # made moves the dynamic level's records. A six-joint arm has no null
    # space to centre in.
    if arm.redundant:
        parameters.set_nominal_joint_position(p.q0)
        parameters.set_joint_centering_gain(scenario.arm.joint_centering_gain_per_s
                                            * np.eye(arm.size))


def _add_supervisor(p: TrialParts) -> None:
    """The control law in the look-and-move executor. One estimator: the
    estimator block learns with it, the law reads what it allows."""
    scenario = p.scenario
    p.estimator = scenario.servo.estimator.make_estimator()
    p.controller = make_controller(scenario.servo, scenario.lens.initial_focal_length_mm,
                                   scenario.lens.min_focal_length_mm,
                                   (scenario.sensor.width_px, scenario.sensor.height_px),
                                   estimator=p.estimator)
    memory = initial_memory(p.controller, p.rig, p.control_plant, p.q0)
    p.supervisor = p.builder.AddNamedSystem("supervisor", ServoSupervisor(
        scenario.servo, scenario.lens.zoom_rate_mm_per_s, p.controller, p.control_plant,
        p.rig.models.arm_model.flange_frame, p.q_limits,
        _flange_pose(p.control_plant, p.rig.models.arm_model.flange_frame, p.q0).rotation(),
        memory, timing=p.timing,
        validation=validation_limits(scenario),
        final_move_error_m=scenario.arm_effects.offset_removal_error
        * scenario.servo.approach_offset_m, pursuit_s=scenario.trial.pursuit_s))


def _add_jacobian_estimator(p: TrialParts) -> None:
    p.jacobian_estimator = p.builder.AddNamedSystem("jacobian_estimator", JacobianEstimatorSystem(
        p.estimator, p.scenario.servo.tick_s))


def _add_capture_log(p: TrialParts) -> None:
    p.capture_log = p.builder.AddNamedSystem("left_camera.capture_log", CaptureLog(
        p.scenario.sensor.frame_period_s, p.scenario.perception.tracker_delay_s))


def _wire_the_arm(p: TrialParts) -> None:
    """The flange command to the arm (and, where the arm is not exact, what
    its encoders read back to the supervisor): the motion's."""
    p.arm = p.motion.wire_arm(p.builder, p.scenario, p.supervisor, p.rig.diagram,
                              p.control_plant, p.rig.models.arm_model.flange_frame, p.q0,
                              p.diff_ik)


def _wire_the_head(p: TrialParts) -> None:
    """The pan-tilt and zoom commands to the head (one unit through the
    turn behind the method's back, where trial.head_turn sets one), and
    each camera's observation back to the supervisor."""
    builder, d, s = p.builder, p.rig.diagram, p.supervisor
    turn = p.scenario.trial.head_turn
    if any(turn.turn_deg):
        p.head_turn = builder.AddNamedSystem(f"{turn.camera}.head_turn",
                                             HeadTurn(turn, p.scenario.servo.tick_s))
        builder.Connect(s.GetOutputPort("memory"), p.head_turn.GetInputPort("memory"))
    for camera in CAMERA_NAMES:
        command = s.GetOutputPort(f"{camera}.pan_tilt_command")
        if p.head_turn is not None and camera == turn.camera:
            builder.Connect(command, p.head_turn.GetInputPort("pan_tilt_command"))
            command = p.head_turn.GetOutputPort("pan_tilt_command")
        p.motion.connect_pan_tilt(builder, command, d, camera)
        builder.Connect(s.GetOutputPort("focal_length_command_mm"),
                        d.GetInputPort(f"{camera}.focal_length_command_mm"))
        builder.Connect(d.GetOutputPort(f"{camera}.observation"),
                        s.GetInputPort(f"{camera.split('_')[0]}_observation"))


def _close_the_loop(p: TrialParts) -> None:
    """Looks, the pseudo-image, learning and contact between the rig, the
    supervisor and the estimator; the left camera's frames to the capture log."""
    builder, d, s, estimator = p.builder, p.rig.diagram, p.supervisor, p.jacobian_estimator
    builder.Connect(s.GetOutputPort("capture_request"), d.GetInputPort("cameras.capture_request"))
    builder.Connect(d.GetOutputPort("pseudo_image"), s.GetInputPort("pseudo_image"))
    builder.Connect(s.GetOutputPort("learning"), estimator.GetInputPort("learning"))
    builder.Connect(estimator.GetOutputPort("model"), s.GetInputPort("jacobian_model"))
    builder.Connect(d.GetOutputPort("contact"), s.GetInputPort("contact"))
    builder.Connect(d.GetOutputPort("left_camera.frame"), p.capture_log.GetInputPort("frame"))


def _add_look_recorder(p: TrialParts) -> None:
    """One side-by-side video frame per look, where a video is asked for:
    one physics step after the trackers' update (see LookRecorder)."""
    if not p.video:
        return
    builder, d, scenario = p.builder, p.rig.diagram, p.scenario
    p.look_recorder = builder.AddNamedSystem("look_recorder", LookRecorder(
        p.rig.cameras, scenario.sensor.frame_period_s,
        scenario.perception.tracker_delay_s + scenario.plant_config.time_step,
        trail=target_trail(p.rig)))
    for side in ("left", "right"):
        builder.Connect(d.GetOutputPort(f"{side}_camera.observation"),
                        p.look_recorder.GetInputPort(f"{side}_observation"))
        builder.Connect(d.GetOutputPort(f"{side}_camera.frame"),
                        p.look_recorder.GetInputPort(f"{side}_frame"))
    builder.Connect(d.GetOutputPort("pseudo_image"), p.look_recorder.GetInputPort("pseudo_image"))
    builder.Connect(p.supervisor.GetOutputPort("memory"), p.look_recorder.GetInputPort("memory"))


# The trial, part by part, in the order its systems are added (the order
# matters: events due at one instant run in it).
TRIAL_STEPS = (_add_the_rig, _add_arm_driver, _add_supervisor, _add_jacobian_estimator,
               _add_capture_log, _wire_the_arm, _wire_the_head, _close_the_loop,
               _add_look_recorder)


def build_trial(scenario: Scenario, meshcat: Meshcat | None = None,
                video: bool = False) -> Trial:
    """The rig with the servo closed around it (TRIAL_STEPS), at the
    scenario's level, decided here once; build once, randomise per trial.
    With ``video`` a LookRecorder keeps a side-by-side frame per look."""
    level = level_of(scenario)
    parts = TrialParts(scenario=scenario, level=level, timing=TimeAccount(), meshcat=meshcat,
                       video=video)
    for step in TRIAL_STEPS:
        step(parts)
    diagram = parts.builder.Build()
    diagram.set_name("activeeye_trial")
    return Trial(diagram=diagram, rig=parts.rig, supervisor=parts.supervisor,
                 diff_ik=parts.diff_ik, control_plant=parts.control_plant,
                 capture_log=parts.capture_log, scenario=scenario, timing=parts.timing,
                 level=level, motion=parts.motion, observations=parts.rig.observations,
                 controller=parts.controller,
                 head_turn=parts.head_turn, look_recorder=parts.look_recorder,
                 jacobian_estimator=parts.jacobian_estimator,
                 arm_model=parts.rig.models.arm_model, q_limits=parts.q_limits,
                 reference_in_flange=_reference_in_flange(parts.rig),
                 arm_effects=parts.arm.arm_effects, arm_encoders=parts.arm.encoders)


def target_trail(rig: Rig):
    """``trail(root_context, camera)`` for the look recorder: the target
    corner's path so far (the ground truth's samples), in that camera's
    pixels as it looks now; None where nothing logs the target (it stands
    still and is not pursued)."""
    log = rig.ground_truth_log
    if log is None:
        return None

    def trail(root_context, camera: str) -> np.ndarray:
        samples = log.GetOutputPort("log").Eval(log.GetMyContextFromRoot(root_context)).samples
        if not samples:
            return np.zeros((0, 2))
        return project_world_point(rig, root_context, camera,
                                   np.array([sample[2] for sample in samples]))
    return trail


def _flange_pose(control_plant: MultibodyPlant, flange: str, q: np.ndarray) -> RigidTransform:
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q)
    return control_plant.GetFrameByName(flange).CalcPoseInWorld(context)


def validation_limits(scenario: Scenario) -> ValidationLimits | None:
    """What looks are checked against (``servo.look_validation``): the
    tracker's sigmas from its error model, and the servo's tolerances."""
    servo, model = scenario.servo, scenario.perception.error_model
    if not servo.look_validation:
        return None
    return ValidationLimits(
        target_sigma_px=np.array(model.target.sigma_px, float),
        reference_sigma_px=np.array(model.reference.sigma_px, float),
        sigmas=servo.validation_sigmas, model_error=servo.validation_model_error,
        disparity_px_per_mm=servo.validation_disparity_px_per_mm,
        initial_focal_mm=scenario.lens.initial_focal_length_mm,
        min_abs_v_px=scenario.perception.min_abs_v_px,
        rsd_method=scenario.perception.rsd_method)


def initial_memory(controller: Controller, rig: Rig, control_plant, q0) -> Memory:
    """The supervisor's memory before a trial: the controller's first state,
    the flange where ``q0`` puts it, the head and lenses as the rig starts."""
    plant_context = rig.plant.CreateDefaultContext()
    pan_tilt = {c: rig.plant.GetPositions(plant_context, rig.models.pan_tilt[c])
                for c in CAMERA_NAMES}
    flange = rig.models.arm_model.flange_frame
    return new_memory(controller, _flange_pose(control_plant, flange, q0).translation(), pan_tilt,
                      rig.scenario.lens.initial_focal_length_mm)


def _reference_in_flange(rig: Rig) -> tuple[RigidTransform, RigidTransform]:
    """The poses of the reference corner and disk in the flange frame."""
    rig_plant = rig.plant
    context = rig_plant.CreateDefaultContext()
    X_WE = rig_plant.GetFrameByName(rig.models.arm_model.flange_frame).CalcPoseInWorld(context)
    return (X_WE.inverse() @ rig_plant.GetFrameByName("reference_corner").CalcPoseInWorld(context),
            X_WE.inverse() @ rig_plant.GetFrameByName("reference_disk").CalcPoseInWorld(context))
