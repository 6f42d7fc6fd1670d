"""The Diagrams, wired in one place from a Scenario: the rig (``build_rig``:
plant, head, lenses, cameras, trackers, the pseudo-image), and the trial
(``build_trial``: the rig with the servo closed around it: differential IK,
the supervisor, the Jacobian estimator, a turn behind the method's back).

The rig's exported ports (``<name>`` is ``left_camera`` or ``right_camera``):

Exported ports (``<name>`` is ``left_camera`` or ``right_camera``):

=================================  ======  ==================================
port                               size    meaning
=================================  ======  ==================================
``iiwa.position_command``          in 7    commanded joint angles, rad (*)
``<name>.pan_tilt_command``        in 2    commanded pan, tilt, rad (*)
``<name>.focal_length_command_mm`` in 1    commanded focal length, mm
``cameras.capture_request``        in 1    optional: capture only when it changes
``iiwa.state``                     out 14  joint angles (rad) and rates (rad/s)
``<name>.pan_tilt_state``          out 4   pan, tilt (rad) and their rates
``<name>.frame``                   out     CameraFrame (abstract): the image
``<name>.observation``             out     CameraObservation: tracked corners
``pseudo_image``                   out     PseudoImage: [u_t-u_f, v_t-v_f, rsd]
``contact``                        out     str: what touches the disks ('' if none)
=================================  ======  ==================================

(*) Not on ideal motion (``motion: ideal``, and the kinematic level), whose
arm and head are posed directly (:mod:`activeeye_drake.kinematic`); the
kinematic level's rig has no renderer either (:mod:`activeeye_drake.levels`).
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import (LightParameter, Meshcat, MeshcatVisualizer,
                              MeshcatVisualizerParams, Role, SceneGraph)
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (DifferentialInverseKinematicsIntegrator,
                                                  DifferentialInverseKinematicsParameters)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder

from activeeye_drake.corner_tracking import tracker_config_for
from activeeye_drake.ideal_motion import ARM_LIMIT_SHARE
from activeeye_drake.levels import Level, level_of
from activeeye_drake.motions import ArmWiring, Motion, motion_of
from activeeye_drake.registry import render_engine
from activeeye_drake.scenario import Scenario, ScenarioError, ServoConfig
from activeeye_drake.scene import (CAMERA_NAMES, IIWA_JOINTS, TASK_BODIES, TRACKED_CORNERS,
                                   RigModels, add_disk_collision_geometry, add_rig_models,
                                   collision_labels, make_arm_control_plant,
                                   filter_stand_from_floor, imperfection_transform,
                                   tracked_disk_face)
from activeeye_drake.servo import Controller, Memory, make_controller, new_memory
from activeeye_drake.servo.look_validation import ValidationLimits
from activeeye_drake.systems.arm_effects import ArmEffects, EncoderReadout
from activeeye_drake.systems.camera import ZoomCamera
from activeeye_drake.systems.capture_log import CaptureLog
from activeeye_drake.systems.head_turn import HeadTurn
from activeeye_drake.systems.jacobian_estimator import JacobianEstimatorSystem
from activeeye_drake.systems.look_recorder import LookRecorder
from activeeye_drake.systems.supervisor import ServoSupervisor
from activeeye_drake.systems.contact_monitor import TaskContactMonitor
from activeeye_drake.systems.contact_world import TaskBodyTwins
from activeeye_drake.systems.frustum_visualizer import FrustumVisualizer
from activeeye_drake.systems.lens import ZoomLens
from activeeye_drake.systems.pseudo_image import PseudoImageSystem
from activeeye_drake.systems.tracker import CornerTracker
from activeeye_drake.timing import TimeAccount

RENDERER_NAME = "renderer"
# Background colour where no geometry is (RGB in [0, 1]); the room's wall and
# floor fill most views anyway.
CLEAR_COLOUR = (0.55, 0.55, 0.55)
# The room's lights, fixed in the world (a light fixed to a camera would shade
# a window camera, turned a few degrees, differently from the full frame). A
# lamp behind the head, a little below the cameras and shining slightly
# upwards, lights what faces the head and leaves the disks' 3.3 mm side and
# top strips unlit (for disks turned up to about 8 degrees), so the faces stand
# out from them: a tracker measures the face, not the silhouette, and a lit
# strip narrower than a pixel cannot be told from the face. A faint light from
# above keeps the floor from going fully black.
LIGHTS = (
    LightParameter(type="directional", frame="world", direction=[-1.0, 0.0, 0.15],
                   intensity=0.9),
    LightParameter(type="directional", frame="world", direction=[-1.0, 0.0, -1.0],
                   intensity=0.04),
)


def make_render_engine(engine: str, clear_colour=CLEAR_COLOUR, lights=LIGHTS):
    """The render engine ``sensor.renderer`` names (render_engines.py), by
    default with the room's background colour and lights."""
    return render_engine(engine).make(clear_colour, lights)


@dc.dataclass
class Rig:
    """The built Diagram and handles into it."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: RigModels
    cameras: dict[str, ZoomCamera]
    lenses: dict[str, ZoomLens]
    trackers: dict[str, CornerTracker]
    scenario: Scenario
    timing: TimeAccount
    meshcat_visualizer: MeshcatVisualizer | None = None

    def initial_commands(self) -> dict[str, np.ndarray]:
        """The command of every exported input port that holds the rig still at
        its initial configuration, keyed by port name."""
        commands = {"iiwa.position_command": np.radians(self.scenario.iiwa.q0_deg)}
        plant_context = self.plant.CreateDefaultContext()
        for name in CAMERA_NAMES:
            unit = self.models.pan_tilt[name]
            commands[f"{name}.pan_tilt_command"] = self.plant.GetPositions(plant_context, unit)
            commands[f"{name}.focal_length_command_mm"] = np.array(
                [self.scenario.lens.initial_focal_length_mm])
        # On ideal motion the rig has no arm or pan-tilt command ports.
        return {port: value for port, value in commands.items()
                if self.diagram.HasInputPort(port)}

    def hold_commands(self, root_context: Context, **overrides: np.ndarray) -> None:
        """Fixes every exported command port: to ``overrides[port]`` (dots in the
        port name written as ``__``) or else to its initial command."""
        commands = self.initial_commands()
        for key, value in overrides.items():
            port = key.replace("__", ".")
            if port not in commands:
                raise KeyError(f"no command port named {port}")
            commands[port] = np.asarray(value, float)
        for port, value in commands.items():
            self.diagram.GetInputPort(port).FixValue(root_context, value)

    def camera_frame(self, root_context: Context, name: str):
        """The latest CameraFrame of a camera (reads state; never renders).
        ``root_context`` may be the rig's own or that of a Diagram around it."""
        return self.diagram.GetOutputPort(f"{name}.frame").Eval(
            self.diagram.GetMyContextFromRoot(root_context))


def _add_contact_monitor(builder: DiagramBuilder, plant: MultibodyPlant,
                         scene_graph: SceneGraph, physical: bool) -> None:
    """The ``contact`` output: on the rig's own SceneGraph when the plant owns
    collision geometry (``physical``), else on a proximity-only world that
    holds the task bodies' twins (a query on the rig's SceneGraph also poses
    every visual in its renderer)."""
    if physical:
        labels, query = collision_labels(plant, scene_graph), scene_graph.get_query_output_port()
    else:
        contact_world = builder.AddNamedSystem("contact_world", SceneGraph())
        twins = builder.AddNamedSystem("task_body_twins", TaskBodyTwins(
            plant, scene_graph, contact_world, TASK_BODIES))
        builder.Connect(plant.get_body_poses_output_port(), twins.GetInputPort("body_poses"))
        builder.Connect(twins.GetOutputPort("geometry_pose"),
                        contact_world.get_source_pose_port(twins.source_id))
        labels, query = twins.labels, contact_world.get_query_output_port()
    contact = builder.AddNamedSystem("contact_monitor", TaskContactMonitor(labels, TASK_BODIES))
    builder.Connect(query, contact.GetInputPort("geometry_query"))
    builder.ExportOutput(contact.GetOutputPort("contact"), "contact")


# The left and right cameras' frustums in Meshcat (RGBA).
FRUSTUM_COLOURS = ((0.1, 0.6, 1.0, 1.0), (1.0, 0.5, 0.1, 1.0))


@dc.dataclass
class RigParts:
    """The rig as its steps build it: what the scenario asks, and every part
    a step has added so far (None until it has)."""

    scenario: Scenario
    level: Level
    motion: Motion
    timing: TimeAccount
    meshcat: Meshcat | None
    builder: DiagramBuilder = dc.field(default_factory=DiagramBuilder)
    plant: MultibodyPlant | None = None
    scene_graph: SceneGraph | None = None
    models: RigModels | None = None
    pseudo_image: PseudoImageSystem | None = None
    cameras: dict = dc.field(default_factory=dict)
    lenses: dict = dc.field(default_factory=dict)
    trackers: dict = dc.field(default_factory=dict)
    visualizer: MeshcatVisualizer | None = None


def _add_plant_and_scene_graph(p: RigParts) -> None:
    """The MultibodyPlant and its SceneGraph, with a render engine where the
    level has one (on ideal motion the runner poses the plant itself:
    activeeye_drake.kinematic; the kinematic level renders nothing either)."""
    p.plant, p.scene_graph = AddMultibodyPlant(p.scenario.plant_config, p.builder)
    if p.level.has_renderer:
        p.scene_graph.AddRenderer(RENDERER_NAME, make_render_engine(p.level.renderer))


def _add_models(p: RigParts) -> None:
    """The arm, the head, the disks and the room, checked against the joints' limits."""
    p.models = add_rig_models(p.plant, p.scenario)
    if p.scenario.collision_geometry:
        add_disk_collision_geometry(p.plant, p.scene_graph)
    p.plant.Finalize()
    _check_joint_limits(p.plant, p.models, p.scenario)
    filter_stand_from_floor(p.plant, p.scene_graph, p.models)


def _add_contact(p: RigParts) -> None:
    _add_contact_monitor(p.builder, p.plant, p.scene_graph,
                         physical=p.scenario.collision_geometry)


def _add_arm_servo(p: RigParts) -> None:
    """What holds the arm at its command (the motion's), and its state out."""
    p.motion.add_arm_servo(p.builder, p.plant, p.models.iiwa, p.scenario.plant_config.time_step,
                           len(IIWA_JOINTS))
    p.builder.ExportOutput(p.plant.get_state_output_port(p.models.iiwa), "iiwa.state")


def _add_pseudo_image(p: RigParts) -> None:
    perception = p.scenario.perception
    p.pseudo_image = p.builder.AddNamedSystem(
        "pseudo_image", PseudoImageSystem(perception.rsd_method, perception.min_abs_v_px))
    p.builder.ExportOutput(p.pseudo_image.GetOutputPort("pseudo_image"), "pseudo_image")


def _add_cameras(p: RigParts) -> None:
    """Per camera: its pan-tilt unit's servo (the motion's), its zoom lens,
    the camera on the tilt link (the right one with the head's
    imperfections) and its corner tracker, into the pseudo-image."""
    scenario, builder, plant = p.scenario, p.builder, p.plant
    X_T_shift, X_C_turn = imperfection_transform(scenario.head.imperfections)
    perception = scenario.perception
    tracker_config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    tracked = tuple(
        (plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(body).index()),
         tracked_disk_face(plant, body, corner)) for body, corner in TRACKED_CORNERS)
    for name in CAMERA_NAMES:
        unit = p.models.pan_tilt[name]
        p.motion.add_pan_tilt_servo(builder, plant, unit, name, scenario.plant_config.time_step)
        builder.ExportOutput(plant.get_state_output_port(unit), f"{name}.pan_tilt_state")

        is_right = name == "right_camera"
        lens = builder.AddNamedSystem(f"{name}.lens", ZoomLens(
            scenario.lens,
            focal_scale=1.0 + (scenario.head.imperfections.focal_mismatch if is_right else 0.0)))
        builder.ExportInput(lens.get_input_port(), f"{name}.focal_length_command_mm")

        X_TC = plant.GetFrameByName("camera_optical", unit).GetFixedPoseInBodyFrame()
        if is_right:
            X_TC = X_T_shift @ X_TC @ X_C_turn
        tilt_body = plant.GetBodyByName("tilt_link", unit)
        camera = builder.AddNamedSystem(name, ZoomCamera(
            scenario.sensor, plant.GetBodyFrameIdOrThrow(tilt_body.index()), X_TC,
            RENDERER_NAME, tracked=tracked,
            window_start_fraction=tracker_config.edge_start_fraction,
            window_reach_px=tracker_config.edge_max_length_px,
            window_margin_px=tracker_config.profile_half_width_px + 3.0,
            background_rgb=tuple(int(round(255 * c)) for c in CLEAR_COLOUR), timing=p.timing,
            stream=CAMERA_NAMES.index(name), renders=p.level.renders))
        builder.Connect(p.scene_graph.get_query_output_port(),
                        camera.GetInputPort("geometry_query"))
        builder.Connect(lens.GetOutputPort("focal_length_mm"),
                        camera.GetInputPort("focal_length_mm"))
        if name == CAMERA_NAMES[0]:
            builder.ExportInput(camera.GetInputPort("capture_request"),
                                "cameras.capture_request")
        else:
            builder.ConnectInput("cameras.capture_request",
                                 camera.GetInputPort("capture_request"))
        builder.ExportOutput(camera.GetOutputPort("frame"), f"{name}.frame")

        tracker = builder.AddNamedSystem(f"{name}.tracker", CornerTracker(
            tracker_config, scenario.sensor.frame_period_s, perception.tracker_delay_s,
            camera.principal_point(), timing=p.timing,
            error_model=None if p.level.renders else perception.error_model,
            image_size_px=(scenario.sensor.width_px, scenario.sensor.height_px),
            stream=CAMERA_NAMES.index(name), latency_frames=perception.latency_frames,
            outliers=(perception.outlier_fraction, perception.outlier_px),
            size_bias_px=perception.size_bias_px))
        builder.Connect(camera.GetOutputPort("frame"), tracker.GetInputPort("frame"))
        builder.ExportOutput(tracker.GetOutputPort("observation"), f"{name}.observation")
        side = name.split("_")[0]
        builder.Connect(tracker.GetOutputPort("observation"),
                        p.pseudo_image.GetInputPort(f"{side}_observation"))
        p.cameras[name], p.lenses[name], p.trackers[name] = camera, lens, tracker


def _add_meshcat(p: RigParts) -> None:
    """The scene and both cameras' frustums in Meshcat, where one is given."""
    if p.meshcat is None:
        return
    builder, plant, models, sensor = p.builder, p.plant, p.models, p.scenario.sensor
    p.visualizer = MeshcatVisualizer.AddToBuilder(
        builder, p.scene_graph, p.meshcat,
        MeshcatVisualizerParams(role=Role.kIllustration, prefix="illustration"))
    frustums = builder.AddNamedSystem("frustums", FrustumVisualizer(
        p.meshcat, {name: (plant.GetBodyByName("tilt_link", models.pan_tilt[name]).index(),
                           plant.GetFrameByName("camera_optical", models.pan_tilt[name])
                           .GetFixedPoseInBodyFrame(), colour)
                    for name, colour in zip(CAMERA_NAMES, FRUSTUM_COLOURS)},
        (sensor.width_px * sensor.pixel_pitch_mm, sensor.height_px * sensor.pixel_pitch_mm),
        p.scenario.lens.initial_focal_length_mm))
    builder.Connect(plant.get_body_poses_output_port(), frustums.GetInputPort("body_poses"))
    for name in CAMERA_NAMES:
        builder.Connect(p.lenses[name].GetOutputPort("focal_length_mm"),
                        frustums.GetInputPort(f"{name}.focal_length_mm"))


# The rig, part by part, in the order its systems are added (the order
# matters: events due at one instant run in it).
RIG_STEPS = (_add_plant_and_scene_graph, _add_models, _add_contact, _add_arm_servo,
             _add_pseudo_image, _add_cameras, _add_meshcat)


def build_rig(scenario: Scenario, meshcat: Meshcat | None = None,
              timing: TimeAccount | None = None, level: Level | None = None) -> Rig:
    """Builds the whole rig (RIG_STEPS): plant and scene graph, the IIWA
    under joint position control with gravity compensation, the pan-tilt
    units, the zoom lenses and the rendering cameras, and (optionally)
    Meshcat. ``timing`` collects the wall time the cameras and trackers
    spend; ``level``: the scenario's (``levels.level_of``), where the caller
    has decided it already."""
    level = level if level is not None else level_of(scenario)
    parts = RigParts(scenario=scenario, level=level, motion=motion_of(level),
                     timing=timing if timing is not None else TimeAccount(), meshcat=meshcat)
    for step in RIG_STEPS:
        step(parts)
    diagram = parts.builder.Build()
    diagram.set_name("activeeye_rig")
    # With drake 1.51's VTK engine, the first SceneGraph context made from a
    # model renders a few edge pixels per frame differently (up to 85 grey
    # levels) from every context made after it, for the same poses and
    # cameras: a trial's record would depend on whether it was the first one
    # run on this rig. One context made and dropped here is the whole cause
    # (tests/test_reproducible_rendering.py): every context a user makes is
    # of the later kind.
    parts.scene_graph.CreateDefaultContext()
    return Rig(diagram=diagram, plant=parts.plant, scene_graph=parts.scene_graph,
               models=parts.models, cameras=parts.cameras, lenses=parts.lenses,
               trackers=parts.trackers, scenario=scenario, timing=parts.timing,
               meshcat_visualizer=parts.visualizer)


def _check_joint_limits(plant: MultibodyPlant, models: RigModels, scenario: Scenario) -> None:
    for i, joint_name in enumerate(IIWA_JOINTS):
        joint = plant.GetJointByName(joint_name, models.iiwa)
        lo, hi = np.degrees(joint.position_lower_limits()[0]), np.degrees(
            joint.position_upper_limits()[0])
        q = scenario.iiwa.q0_deg[i]
        if not lo <= q <= hi:
            raise ScenarioError(
                f"iiwa.q0_deg[{i}] = {q} is outside {joint_name}'s limits "
                f"[{lo:.1f}, {hi:.1f}] deg")
    context = plant.CreateDefaultContext()
    for name, unit in models.pan_tilt.items():
        for joint_name in ("pan", "tilt"):
            joint = plant.GetJointByName(joint_name, unit)
            q = joint.get_angle(context)
            if not joint.position_lower_limits()[0] <= q <= joint.position_upper_limits()[0]:
                raise ScenarioError(
                    f"head.initial_aim_point_W_m = {scenario.head.initial_aim_point_W_m} "
                    f"needs {name} {joint_name} = {np.degrees(q):.1f} deg, outside its "
                    "limits")


# ---- the trial: the rig with the servo closed around it -------------------
# The IIWA's elbow: joint 4.
ELBOW = 3


def servo_joint_limits(control_plant, servo: ServoConfig) -> tuple[np.ndarray, np.ndarray]:
    """The joint bounds differential IK keeps the arm inside, and a trial's
    start and goal are solved inside: ``servo.joint_margin_deg`` inside each
    joint's limits, the elbow bent by ``servo.elbow_bend_deg`` at least."""
    margin = np.radians(servo.joint_margin_deg)
    lower = control_plant.GetPositionLowerLimits() + margin
    upper = control_plant.GetPositionUpperLimits() - margin
    upper[ELBOW] = min(upper[ELBOW], -np.radians(servo.elbow_bend_deg))
    return lower, upper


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
    # The level it was built at (levels.level_of, decided once here), and
    # the motion that level's trials run with (how run_trial advances it).
    level: Level
    motion: Motion
    # The control law the supervisor's executor runs.
    controller: Controller
    # The turn behind the method's back (None unless trial.head_turn is set).
    head_turn: HeadTurn | None = None
    # One video frame per look (None unless built with video=True).
    look_recorder: LookRecorder | None = None
    # Learns J from what the supervisor sends it.
    jacobian_estimator: JacobianEstimatorSystem | None = None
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
    motion: Motion
    timing: TimeAccount
    meshcat: Meshcat | None
    video: bool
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
    p.rig = build_rig(p.scenario, meshcat=p.meshcat, timing=p.timing, level=p.level)
    p.builder.AddNamedSystem("rig", p.rig.diagram)


def _add_arm_driver(p: TrialParts) -> None:
    """The arm's control model, the joint bounds the servo keeps, and what
    turns the flange command into joint commands (the motion's:
    differential IK on dynamic motion)."""
    scenario = p.scenario
    p.control_plant = make_arm_control_plant()
    parameters = DifferentialInverseKinematicsParameters(p.control_plant.num_positions(),
                                                         p.control_plant.num_velocities())
    p.q_limits = servo_joint_limits(p.control_plant, scenario.servo)
    parameters.set_joint_position_limits(p.q_limits)
    parameters.set_joint_velocity_limits(
        (ARM_LIMIT_SHARE * p.control_plant.GetVelocityLowerLimits(),
         ARM_LIMIT_SHARE * p.control_plant.GetVelocityUpperLimits()))
    p.diff_ik = p.motion.add_arm_driver(p.builder, p.control_plant,
                                        p.control_plant.GetFrameByName("iiwa_link_ee"),
                                        parameters)
    p.q0 = np.radians(scenario.iiwa.q0_deg)
    # Drake's integrator copies its parameters when it is made: the nominal
    # pose and the centering gain set here do not reach it (its parameters
    # keep zeros), so iiwa.joint_centering_gain_per_s has no effect. Every
    # published record was made so; setting them before the integrator is
    # made moves the dynamic level's records.
    parameters.set_nominal_joint_position(p.q0)
    parameters.set_joint_centering_gain(scenario.iiwa.joint_centering_gain_per_s
                                        * np.eye(p.control_plant.num_positions()))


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
        p.q_limits, _flange_pose(p.control_plant, p.q0).rotation(), memory, timing=p.timing,
        validation=validation_limits(scenario)))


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
                              p.control_plant, p.q0, p.diff_ik)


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
        scenario.perception.tracker_delay_s + scenario.plant_config.time_step))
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
    parts = TrialParts(scenario=scenario, level=level, motion=motion_of(level),
                       timing=TimeAccount(), meshcat=meshcat, video=video)
    for step in TRIAL_STEPS:
        step(parts)
    diagram = parts.builder.Build()
    diagram.set_name("activeeye_trial")
    return Trial(diagram=diagram, rig=parts.rig, supervisor=parts.supervisor,
                 diff_ik=parts.diff_ik, control_plant=parts.control_plant,
                 capture_log=parts.capture_log, scenario=scenario, timing=parts.timing,
                 level=level, motion=parts.motion, controller=parts.controller,
                 head_turn=parts.head_turn, look_recorder=parts.look_recorder,
                 jacobian_estimator=parts.jacobian_estimator, q_limits=parts.q_limits,
                 reference_in_flange=_reference_in_flange(parts.rig),
                 arm_effects=parts.arm.arm_effects, arm_encoders=parts.arm.encoders)


def _flange_pose(control_plant: MultibodyPlant, q: np.ndarray) -> RigidTransform:
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q)
    return control_plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(context)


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
    return new_memory(controller, _flange_pose(control_plant, q0).translation(), pan_tilt,
                      rig.scenario.lens.initial_focal_length_mm)


def _reference_in_flange(rig: Rig) -> tuple[RigidTransform, RigidTransform]:
    """The poses of the reference corner and disk in the flange frame."""
    rig_plant = rig.plant
    context = rig_plant.CreateDefaultContext()
    X_WE = rig_plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(context)
    return (X_WE.inverse() @ rig_plant.GetFrameByName("reference_corner").CalcPoseInWorld(context),
            X_WE.inverse() @ rig_plant.GetFrameByName("reference_disk").CalcPoseInWorld(context))
