"""The rig's Diagram, wired from a Scenario as an ordered list of steps
(``RIG_STEPS``): the plant and its SceneGraph, the models, contact, the arm's
and the pan-tilt units' servos (the motion's), the lenses, cameras and
trackers, the pseudo-image, Meshcat. ``activeeye_drake.diagram`` closes the
servo around it.

Exported ports (``<name>`` is ``left_camera`` or ``right_camera``; n is the
arm's number of joints, rig/arms.py):

=================================  ======  ==================================
port                               size    meaning
=================================  ======  ==================================
``arm.position_command``           in n    commanded joint angles, rad (*)
``<name>.pan_tilt_command``        in 2    commanded pan, tilt, rad (*)
``<name>.focal_length_command_mm`` in 1    commanded focal length, mm
``cameras.capture_request``        in 1    optional: capture only when it changes
``arm.state``                      out 2n  joint angles (rad) and rates (rad/s)
``<name>.pan_tilt_state``          out 4   pan, tilt (rad) and their rates
``<name>.frame``                   out     CameraFrame (abstract): the image
``<name>.observation``             out     CameraObservation: tracked corners
``pseudo_image``                   out     PseudoImage: [u_t-u_f, v_t-v_f, rsd]
``contact``                        out     str: what touches the disks ('' if none)
=================================  ======  ==================================

(*) Not on ideal motion (``motion: ideal``, and the kinematic level), whose
arm and head are posed directly (:mod:`activeeye_drake.fidelity.kinematic`); the
kinematic level's rig has no renderer either (:mod:`activeeye_drake.fidelity.levels`).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.geometry import (LightParameter, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams,
                              Role, SceneGraph)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder

from activeeye_drake.rig.corner_tracking import tracker_config_for
from activeeye_drake.fidelity.levels import Level, level_of
from activeeye_drake.motions import Motion, motion_of
from activeeye_drake.observations import Observations, observations_of
from activeeye_drake.registry import render_engine
from activeeye_drake.scenario import Scenario, ScenarioError
from activeeye_drake.rig.arms import filter_arm_collisions
from activeeye_drake.rig.scene import (CAMERA_NAMES, TASK_BODIES, TRACKED_CORNERS,
                                       RigModels, add_disk_collision_geometry, add_rig_models,
                                       collision_labels, filter_stand_from_floor,
                                       imperfection_transform, tracked_disk_face)
from activeeye_drake.systems.camera import ZoomCamera
from activeeye_drake.systems.contact_monitor import TaskContactMonitor
from activeeye_drake.systems.contact_world import TaskBodyTwins
from activeeye_drake.systems.frustum_visualizer import FrustumVisualizer
from activeeye_drake.systems.ground_truth_log import GroundTruthLog
from activeeye_drake.systems.lens import ZoomLens
from activeeye_drake.systems.pseudo_image import PseudoImageSystem
from activeeye_drake.systems.target_stage import TargetStage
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
    # The level it was built at, how its arm and head move and what its
    # trackers see (each decided once, in build_rig).
    level: Level | None = None
    motion: Motion | None = None
    observations: Observations | None = None
    # Where the target moves (scenario.target_motion): its stage; and where
    # it moves or is pursued, the ground truth's samples over time (None else).
    target_stage: TargetStage | None = None
    ground_truth_log: GroundTruthLog | None = None

    def initial_commands(self) -> dict[str, np.ndarray]:
        """The command of every exported input port that holds the rig still at
        its initial configuration, keyed by port name."""
        commands = {"arm.position_command": self.models.arm_model.q0.copy()}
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
    observations: Observations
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
    target_stage: TargetStage | None = None
    ground_truth_log: GroundTruthLog | None = None


def _add_plant_and_scene_graph(p: RigParts) -> None:
    """The MultibodyPlant and its SceneGraph, with a render engine where the
    level has one (on ideal motion the runner poses the plant itself:
    activeeye_drake.fidelity.kinematic; the kinematic level renders nothing either)."""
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
    if not p.models.arm_model.shipped and not p.scenario.collision_geometry:
        filter_arm_collisions(p.plant, p.scene_graph, p.models.arm)


def _add_contact(p: RigParts) -> None:
    _add_contact_monitor(p.builder, p.plant, p.scene_graph,
                         physical=p.scenario.collision_geometry)


def _add_arm_servo(p: RigParts) -> None:
    """What holds the arm at its command (the motion's), and its state out."""
    p.motion.add_arm_servo(p.builder, p.plant, p.models.arm, p.scenario.plant_config.time_step,
                           p.models.arm_model.size)
    p.builder.ExportOutput(p.plant.get_state_output_port(p.models.arm), "arm.state")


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
            stream=CAMERA_NAMES.index(name), renders=p.observations.renders))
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
            error_model=p.observations.tracker_error_model(perception),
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
        (sensor.width_px * sensor.pixel_size_mm()[0],
         sensor.height_px * sensor.pixel_size_mm()[1]),
        p.scenario.lens.initial_focal_length_mm))
    builder.Connect(plant.get_body_poses_output_port(), frustums.GetInputPort("body_poses"))
    for name in CAMERA_NAMES:
        builder.Connect(p.lenses[name].GetOutputPort("focal_length_mm"),
                        frustums.GetInputPort(f"{name}.focal_length_mm"))


def _add_target_stage(p: RigParts) -> None:
    """A target that moves: its stage, pushing the free target body along
    its path in the plant (the kinematic level's runner poses it there
    itself); and, where it moves or is pursued, the ground truth's log of
    both corners over time. Nothing for the paper's still target."""
    scenario, builder, plant = p.scenario, p.builder, p.plant
    if scenario.target_motion.moves:
        p.target_stage = builder.AddNamedSystem("target_stage",
                                                TargetStage(plant, scenario.target_motion))
        builder.Connect(plant.get_body_poses_output_port(),
                        p.target_stage.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        p.target_stage.GetInputPort("body_spatial_velocities"))
        builder.Connect(p.target_stage.GetOutputPort("applied_spatial_force"),
                        plant.get_applied_spatial_force_input_port())
    if scenario.target_motion.moves or scenario.trial.pursuit_s > 0:
        p.ground_truth_log = builder.AddNamedSystem("ground_truth_log", GroundTruthLog(
            plant, scenario.trial.pursuit_sample_s, steps=not p.level.ideal_motion))
        builder.Connect(plant.get_body_poses_output_port(),
                        p.ground_truth_log.GetInputPort("body_poses"))


# The rig, part by part, in the order its systems are added (the order
# matters: events due at one instant run in it).
RIG_STEPS = (_add_plant_and_scene_graph, _add_models, _add_contact, _add_arm_servo,
             _add_pseudo_image, _add_cameras, _add_meshcat, _add_target_stage)


def build_rig(scenario: Scenario, meshcat: Meshcat | None = None,
              timing: TimeAccount | None = None, level: Level | None = None) -> Rig:
    """Builds the whole rig (RIG_STEPS): plant and scene graph, the arm
    (``scenario.arm``, rig/arms.py) under joint position control with gravity compensation, the pan-tilt
    units, the zoom lenses and the rendering cameras, and (optionally)
    Meshcat. ``timing`` collects the wall time the cameras and trackers
    spend; ``level``: the scenario's (``levels.level_of``), where the caller
    has decided it already."""
    level = level if level is not None else level_of(scenario)
    parts = RigParts(scenario=scenario, level=level, motion=motion_of(level),
                     observations=observations_of(level),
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
               meshcat_visualizer=parts.visualizer, level=level, motion=parts.motion,
               observations=parts.observations, target_stage=parts.target_stage,
               ground_truth_log=parts.ground_truth_log)


def _check_joint_limits(plant: MultibodyPlant, models: RigModels, scenario: Scenario) -> None:
    """The pan-tilt units' start inside their limits (the arm's start is
    checked where the arm is read: rig.arms.arm_model)."""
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
