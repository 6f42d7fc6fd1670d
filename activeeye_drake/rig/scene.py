"""The rig's models in one MultibodyPlant: the arm (rig/arms.py) with its
reference disk, the target disk, the stereo head (mount and two pan-tilt
units) and the room."""

from __future__ import annotations

import dataclasses as dc
import functools
import re

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role, SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, PdControllerGains

from activeeye_drake.rig.optics import pan_tilt_towards
from activeeye_drake.rig.arms import ArmModel, add_arm, checked_arm
from activeeye_drake.rig.resources import model_text
from activeeye_drake.scenario import MountingImperfections, Scenario
from activeeye_drake.rig.sensor import TrackedFace

CAMERA_NAMES = ("left_camera", "right_camera")
# Pan-tilt unit geometry, from models/pan_tilt_unit.sdf: the tilt axis (and the
# optical centre on it) stands this high above the unit's base frame.
TILT_AXIS_HEIGHT_M = 0.11


@dc.dataclass(frozen=True)
class RigModels:
    """Model instances of the rig in its plant."""

    arm: ModelInstanceIndex
    reference_disk: ModelInstanceIndex
    target_disk: ModelInstanceIndex
    head_mount: ModelInstanceIndex
    lab: ModelInstanceIndex
    # Pan-tilt unit of each camera, keyed by camera name.
    pan_tilt: dict[str, ModelInstanceIndex]
    # The arm as the scenario resolves it (its joints, start, flange).
    arm_model: ArmModel | None = None


def pose_from_config(xyz_m, rpy_deg) -> RigidTransform:
    return RigidTransform(RollPitchYaw(np.radians(rpy_deg)), np.asarray(xyz_m, float))


def X_W_head_mount(scenario: Scenario) -> RigidTransform:
    """The head mount's frame: at the bar's top centre, +x towards the robot."""
    return RigidTransform(RotationMatrix.MakeZRotation(np.pi), scenario.head.position_W_m)


def X_H_pan_tilt_base(camera: str, baseline_m: float) -> RigidTransform:
    """Pose of a pan-tilt unit's base in the head mount frame (+y: head's left)."""
    side = 1.0 if camera == "left_camera" else -1.0
    return RigidTransform([0.0, side * baseline_m / 2.0, 0.0])


def imperfection_transform(imp: MountingImperfections) -> tuple[RigidTransform, RigidTransform]:
    """How the right camera's optical frame departs from its nominal mount.

    Returns ``(X_T_shift, X_C_turn)``: a translation in the tilt-link frame (the
    vertical offset, +z up) applied before the nominal optical frame, and a
    rotation in the optical frame (cyclotorsion about the optical axis, then
    extra tilt about the image x axis, positive looking down) applied after.
    """
    X_T_shift = RigidTransform([0.0, 0.0, imp.vertical_offset_mm / 1000.0])
    R_turn = (RotationMatrix.MakeZRotation(np.radians(imp.cyclotorsion_deg))
              @ RotationMatrix.MakeXRotation(-np.radians(imp.tilt_difference_deg)))
    return X_T_shift, RigidTransform(R_turn, [0.0, 0.0, 0.0])


def _add_model(parser: Parser, filename: str, collision_geometry: bool = True,
               text: str | None = None) -> ModelInstanceIndex:
    """Parses one model of models/ (see model_text), or ``text`` in its place."""
    return parser.AddModelsFromString(
        model_text(filename, collision_geometry) if text is None else text, "sdf")[0]


# A 3.5-inch cartridge's face: 90 mm wide (y), 94 mm tall (z), 3.3 mm thick (x).
DISK_SIZE_M = (0.0033, 0.090, 0.094)
_DISK_FACE = re.compile(r'( *)<visual name="(\w+)_face_wide">.*?'
                        r'<visual name="\2_round_corner_3">.*?</visual>\n', re.S)
_DIFFUSE = re.compile(r"<diffuse>([^<]*)</diffuse>")


@functools.lru_cache(maxsize=None)
def rounded_disk_text(filename: str, corner_radius_m: float) -> str:
    """A disk model's SDFormat text with its face built for this corner
    radius: two crossed boxes, each short of the outline by the radius at
    both ends, and a cylinder at each corner (one box, sharp, at radius 0).
    The model files are drawn at 2.5 mm, which gives them back exactly
    (tests/test_paper_lab.py)."""
    text = model_text(filename)
    match = _DISK_FACE.search(text)
    if match is None:
        raise ValueError(f"{filename} has no face built of boxes and corners to rebuild")
    indent, name = match.group(1), match.group(2)
    diffuse = _DIFFUSE.search(match.group(0)).group(1)
    thick, wide, tall = DISK_SIZE_M
    r = float(corner_radius_m)
    material = f"<material><diffuse>{diffuse}</diffuse></material>"

    def visual(suffix: str, geometry: str, pose: str = "") -> str:
        inner = indent + "  "
        pose_line = f"{inner}<pose>{pose}</pose>\n" if pose else ""
        return (f'{indent}<visual name="{name}_{suffix}">\n{pose_line}'
                f"{inner}<geometry>{geometry}</geometry>\n{inner}{material}\n{indent}</visual>\n")

    if r == 0.0:
        faces = visual("face_wide", f"<box><size>{thick} {wide} {tall}</size></box>")
    else:
        faces = (visual("face_wide", f"<box><size>{thick} {wide - 2 * r} {tall}</size></box>")
                 + visual("face_tall", f"<box><size>{thick} {wide} {tall - 2 * r}</size></box>"))
        for i, (sy, sz) in enumerate(((1, 1), (-1, 1), (1, -1), (-1, -1))):
            y, z = sy * (wide / 2 - r), sz * (tall / 2 - r)
            faces += visual(f"round_corner_{i}",
                            f"<cylinder><radius>{r!r}</radius><length>{thick}</length></cylinder>",
                            f"0 {y:.5f} {z:.5f} 0 1.570796326794897 0")
    return text[:match.start()] + faces + text[match.end():]


def add_rig_models(plant: MultibodyPlant, scenario: Scenario) -> RigModels:
    """Parses and places every model of the rig; call before Finalize()."""
    # The arm is read first (rig.arms.arm_model parses it once per process,
    # into a plant of its own): what that allocates comes before every id of
    # the rig's geometry, not between them. The renderer's output depends on
    # the spacing of those ids (measured: one id allocated between the
    # room's and the arm's moves a rendered trial's final error by 0.06 mm).
    arm = checked_arm(scenario)
    parser = Parser(plant)
    lab = _add_model(parser, "lab.sdf", scenario.collision_geometry)
    # The room is fixed in the world (unwelded it would be a free 1 kg body,
    # held up only by the gravity compensation).
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("room", lab))
    arm_instance = add_arm(plant, scenario.arm, arm, scenario.collision_geometry)
    radius_m = scenario.disk.corner_radius_mm / 1000.0
    reference = _add_model(parser, "reference_disk.sdf",
                           text=rounded_disk_text("reference_disk.sdf", radius_m))
    plant.WeldFrames(plant.GetFrameByName(arm.flange_frame, arm_instance),
                     plant.GetFrameByName("holder_mount", reference))
    target = _add_model(parser, "target_disk.sdf",
                        text=rounded_disk_text("target_disk.sdf", radius_m))
    # The target stands still on its stand: a free body with gravity off, so
    # its pose is context state that a trial can re-draw. Both disks get
    # collision twins (add_disk_collision_geometry, or the contact world of
    # systems.contact_world), so contact between them is found; the target's
    # post never touches the floor (filter_stand_from_floor).
    plant.gravity_field().set_enabled(target, False)
    plant.SetDefaultFloatingBaseBodyPose(
        plant.GetBodyByName("target_disk", target),
        pose_from_config(scenario.target_disk_pose.xyz_m, scenario.target_disk_pose.rpy_deg))

    head = scenario.head
    X_WH = X_W_head_mount(scenario)
    mount = _add_model(parser, "stereo_head_mount.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("mount", mount), X_WH)
    pan_tilt = {}
    for camera in CAMERA_NAMES:
        parser.SetAutoRenaming(True)
        unit = _add_model(parser, "pan_tilt_unit.sdf")
        parser.SetAutoRenaming(False)
        plant.RenameModelInstance(unit, f"{camera}_pan_tilt")
        X_WU = X_WH @ X_H_pan_tilt_base(camera, head.baseline_m)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", unit), X_WU)
        pan, tilt = pan_tilt_towards(X_WU.inverse() @ np.asarray(head.initial_aim_point_W_m),
                                     TILT_AXIS_HEIGHT_M)
        plant.GetJointByName("pan", unit).set_default_angle(pan)
        plant.GetJointByName("tilt", unit).set_default_angle(tilt)
        for joint_name in ("pan", "tilt"):
            _set_gains(plant, unit, joint_name, head.kp_Nm_per_rad, head.kd_Nms_per_rad)
        pan_tilt[camera] = unit

    return RigModels(arm=arm_instance, reference_disk=reference, target_disk=target,
                     head_mount=mount, lab=lab, pan_tilt=pan_tilt, arm_model=arm)


# The bodies whose contact with anything ends a trial (TaskContactMonitor).
TASK_BODIES = frozenset({"reference_disk", "target_disk"})


def add_disk_collision_geometry(plant: MultibodyPlant, scene_graph: SceneGraph) -> None:
    """Gives each of the task's bodies a plant-owned collision twin of every
    visual it has (the face's boxes, the rounded corners, the post, the
    holder), so that contact forces act. Call after every model is parsed and
    before Finalize(): the twins' geometry ids then come after every
    visual's, so the renderer draws the scene exactly as it did before they
    existed (it orders its actors by id). The plant then computes contact
    every step (twice the cost of a step without); a rig that only detects
    contact keeps its twins in a world of their own
    (``systems.contact_world``)."""
    inspector = scene_graph.model_inspector()
    for name in sorted(TASK_BODIES):
        body = plant.GetBodyByName(name)
        frame_id = plant.GetBodyFrameIdOrThrow(body.index())
        for geometry in inspector.GetGeometries(frame_id, Role.kIllustration):
            twin_name = inspector.GetName(geometry).split("::")[-1] + "_collision"
            plant.RegisterCollisionGeometry(body, inspector.GetPoseInFrame(geometry),
                                            inspector.GetShape(geometry), twin_name,
                                            CoulombFriction(0.5, 0.5))


def filter_stand_from_floor(plant: MultibodyPlant, scene_graph: SceneGraph,
                            models: RigModels) -> None:
    """The target's post stands on the floor, by construction: no contact
    between the two (call after Finalize())."""
    inspector = scene_graph.model_inspector()
    target = GeometrySet(_proximity_geometries(plant, inspector, [plant.GetBodyByName("target_disk")]))
    room = GeometrySet(_proximity_geometries(
        plant, inspector, [plant.get_body(b) for b in plant.GetBodyIndices(models.lab)]))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(target, room))


def collision_labels(plant: MultibodyPlant, scene_graph: SceneGraph) -> dict:
    """Each collision geometry's name for contact reports: its body's name,
    with ``: post`` for the target's stand post."""
    inspector = scene_graph.model_inspector()
    labels = {}
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        for geometry in _proximity_geometries(plant, inspector, [body]):
            part = ": post" if "post" in inspector.GetName(geometry) else ""
            labels[geometry] = body.name() + part
    return labels


def _proximity_geometries(plant: MultibodyPlant, inspector, bodies) -> list:
    """The bodies' geometries with the proximity role: the plant's collision
    geometry and any twin registered with SceneGraph alone."""
    return [g for body in bodies
            for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()),
                                             Role.kProximity)]


# The disks and the corner of each that the trackers measure.
TRACKED_CORNERS = (("target_disk", "target_corner"), ("reference_disk", "reference_corner"))


def tracked_disk_face(plant: MultibodyPlant, body_name: str, corner_frame: str) -> TrackedFace:
    """A disk's tracked corner, the face vertices next to it and the disk's
    eight box corners, in the disk's body frame. The disk frame sits at the
    disk's centre (models/*_disk.sdf), so the face is the corner's position
    mirrored in y and z, and the back face mirrors it in x too."""
    frame = plant.GetFrameByName(corner_frame)
    body_frame = plant.GetBodyByName(body_name).body_frame()
    assert frame.body().index() == body_frame.body().index()
    x, y, z = frame.GetFixedPoseInBodyFrame().translation()
    outline = np.array([[sx * x, sy * y, sz * z] for sx in (1, -1) for sy in (1, -1)
                        for sz in (1, -1)])
    return TrackedFace(p_B_corner=np.array([x, y, z]),
                       p_B_neighbours=np.array([[x, -y, z], [x, y, -z]]),
                       p_B_outline=outline)


def _set_gains(plant, instance, joint_name: str, kp: float, kd: float) -> None:
    # The SDFormat parser names each joint's actuator after the joint.
    plant.GetJointActuatorByName(joint_name, instance).set_controller_gains(
        PdControllerGains(p=kp, d=kd))
