"""The rig's Diagram, wired in one place from a Scenario.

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

(*) Not at the kinematic fidelity level, whose arm and head are posed
directly (:mod:`activeeye_drake.kinematic`); its rig has no renderer either.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.geometry import (LightParameter, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams,
                              MakeRenderEngineVtk, RenderEngineVtkParams, Role,
                              SceneGraph)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from activeeye_drake.corner_tracking import tracker_config_for
from activeeye_drake.scenario import Scenario, ScenarioError
from activeeye_drake.scene import (CAMERA_NAMES, IIWA_JOINTS, TASK_BODIES, TRACKED_CORNERS,
                                   RigModels, add_disk_collision_geometry, add_rig_models,
                                   collision_labels,
                                   filter_stand_from_floor, imperfection_transform,
                                   tracked_disk_face)
from activeeye_drake.systems.camera import ZoomCamera
from activeeye_drake.systems.contact_monitor import TaskContactMonitor
from activeeye_drake.systems.contact_world import TaskBodyTwins
from activeeye_drake.systems.frustum_visualizer import FrustumVisualizer
from activeeye_drake.systems.lens import ZoomLens
from activeeye_drake.systems.pseudo_image import PseudoImageSystem
from activeeye_drake.systems.tracker import CornerTracker
from activeeye_drake.timing import TimeAccount

RENDERER_NAME = "vtk"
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
        # The kinematic level's rig has no arm or pan-tilt command ports.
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


def build_rig(scenario: Scenario, meshcat: Meshcat | None = None,
              timing: TimeAccount | None = None) -> Rig:
    """Builds the whole rig: plant and scene graph, the IIWA under joint position
    control with gravity compensation, the pan-tilt units, the zoom lenses and
    the rendering cameras, and (optionally) Meshcat. ``timing`` collects the
    wall time the cameras and trackers spend."""
    timing = timing if timing is not None else TimeAccount()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    # The kinematic level poses the plant itself and renders nothing
    # (activeeye_drake.kinematic): no renderer, no servos.
    kinematic = scenario.sensor.kinematic
    if not kinematic:
        scene_graph.AddRenderer(RENDERER_NAME, MakeRenderEngineVtk(RenderEngineVtkParams(
            default_clear_color=list(CLEAR_COLOUR), lights=list(LIGHTS))))
    models = add_rig_models(plant, scenario)
    if scenario.collision_geometry:
        add_disk_collision_geometry(plant, scene_graph)
    plant.Finalize()
    _check_joint_limits(plant, models, scenario)
    filter_stand_from_floor(plant, scene_graph, models)
    time_step = scenario.plant_config.time_step
    _add_contact_monitor(builder, plant, scene_graph, physical=scenario.collision_geometry)

    if not kinematic:
        # Exact gravity compensation of every body (the IIWA's own controller
        # does this); the plant's PD servos then hold the commanded positions.
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
        builder.Connect(gravity.get_output_port_generalized_force(),
                        plant.get_applied_generalized_force_input_port())
        iiwa_command = builder.AddNamedSystem(
            "iiwa.command_to_desired_state",
            StateInterpolatorWithDiscreteDerivative(len(IIWA_JOINTS), time_step,
                                                    suppress_initial_transient=True))
        builder.Connect(iiwa_command.get_output_port(),
                        plant.get_desired_state_input_port(models.iiwa))
        builder.ExportInput(iiwa_command.get_input_port(), "iiwa.position_command")
    builder.ExportOutput(plant.get_state_output_port(models.iiwa), "iiwa.state")

    X_T_shift, X_C_turn = imperfection_transform(scenario.head.imperfections)
    perception = scenario.perception
    tracker_config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    pseudo_image = builder.AddNamedSystem(
        "pseudo_image", PseudoImageSystem(perception.rsd_method, perception.min_abs_v_px))
    builder.ExportOutput(pseudo_image.GetOutputPort("pseudo_image"), "pseudo_image")
    cameras, lenses, trackers = {}, {}, {}
    tracked = tuple(
        (plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(body).index()),
         tracked_disk_face(plant, body, corner)) for body, corner in TRACKED_CORNERS)
    for name in CAMERA_NAMES:
        unit = models.pan_tilt[name]
        if not kinematic:
            pan_tilt = builder.AddNamedSystem(
                f"{name}.pan_tilt_command_to_desired_state",
                StateInterpolatorWithDiscreteDerivative(2, time_step,
                                                        suppress_initial_transient=True))
            builder.Connect(pan_tilt.get_output_port(), plant.get_desired_state_input_port(unit))
            builder.ExportInput(pan_tilt.get_input_port(), f"{name}.pan_tilt_command")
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
            background_rgb=tuple(int(round(255 * c)) for c in CLEAR_COLOUR), timing=timing,
            stream=CAMERA_NAMES.index(name)))
        builder.Connect(scene_graph.get_query_output_port(),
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
            camera.principal_point(), timing=timing,
            error_model=None if scenario.sensor.renders else perception.error_model,
            image_size_px=(scenario.sensor.width_px, scenario.sensor.height_px),
            stream=CAMERA_NAMES.index(name), latency_frames=perception.latency_frames,
            outliers=(perception.outlier_fraction, perception.outlier_px),
            size_bias_px=perception.size_bias_px))
        builder.Connect(camera.GetOutputPort("frame"), tracker.GetInputPort("frame"))
        builder.ExportOutput(tracker.GetOutputPort("observation"), f"{name}.observation")
        side = name.split("_")[0]
        builder.Connect(tracker.GetOutputPort("observation"),
                        pseudo_image.GetInputPort(f"{side}_observation"))
        cameras[name], lenses[name], trackers[name] = camera, lens, tracker

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix="illustration"))
        sensor = scenario.sensor
        frustums = builder.AddNamedSystem("frustums", FrustumVisualizer(
            meshcat, {name: (plant.GetBodyByName("tilt_link", models.pan_tilt[name]).index(),
                             plant.GetFrameByName("camera_optical", models.pan_tilt[name])
                             .GetFixedPoseInBodyFrame(), colour)
                      for name, colour in zip(CAMERA_NAMES, FRUSTUM_COLOURS)},
            (sensor.width_px * sensor.pixel_pitch_mm, sensor.height_px * sensor.pixel_pitch_mm),
            scenario.lens.initial_focal_length_mm))
        builder.Connect(plant.get_body_poses_output_port(), frustums.GetInputPort("body_poses"))
        for name in CAMERA_NAMES:
            builder.Connect(lenses[name].GetOutputPort("focal_length_mm"),
                            frustums.GetInputPort(f"{name}.focal_length_mm"))
    diagram = builder.Build()
    diagram.set_name("activeeye_rig")
    # With drake 1.51's VTK engine, the first SceneGraph context made from a
    # model renders a few edge pixels per frame differently (up to 85 grey
    # levels) from every context made after it, for the same poses and
    # cameras: a trial's record would depend on whether it was the first one
    # run on this rig. One context made and dropped here is the whole cause
    # (tests/test_reproducible_rendering.py): every context a user makes is
    # of the later kind.
    scene_graph.CreateDefaultContext()
    return Rig(diagram=diagram, plant=plant, scene_graph=scene_graph, models=models,
               cameras=cameras, lenses=lenses, trackers=trackers, scenario=scenario,
               timing=timing, meshcat_visualizer=visualizer)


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
