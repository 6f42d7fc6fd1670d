"""The arm that holds the reference disk, from the scenario's ``arm``
section: a shipped model of models/ (``SHIPPED_ARMS``) or a user's SDFormat
or URDF file, read once into an :class:`ArmModel` (its joints, their limits,
the start, the servo's gains, where its base stands, its flange) that the
rig, the servo and the kinematic level take. Nothing else in the package
knows how many joints an arm has.

The controller plans in the world frame, with its own copy of the arm
welded where the arm stands (``make_arm_control_plant``), as the IIWA's at
the world origin always was.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import os
from pathlib import Path

from xml.etree import ElementTree

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role, SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (JointActuatorIndex, ModelInstanceIndex, PdControllerGains,
                                    RevoluteJoint)
from pydrake.solvers import Solve

from activeeye_drake.rig.resources import model_text
from activeeye_drake.scenario import ArmConfig, ScenarioError, ServoConfig

# A user's arm without gains of its own gets them scaled from its joints'
# effort limits as the IIWA's are (its first joints: 4000 Nm/rad for 320 Nm,
# 150 Nms/rad for 4000 Nm/rad): the full effort at 0.08 rad of error.
KP_PER_EFFORT_PER_RAD = 12.5
KD_PER_KP_S = 0.0375
# ... and, where its model gives no effort limits, one gain for all joints:
# the IIWA's middle joints'.
DEFAULT_KP_NM_PER_RAD = 2500.0
DEFAULT_KD_NMS_PER_RAD = 80.0
# A joint's acceleration limit where the model gives none (URDF cannot),
# rad/s^2: the order of the IIWA's (8.6-15.7) and the UR5e's.
DEFAULT_ACCELERATION_RAD_S2 = 10.0
# How far the reference disk and its holder reach from the flange, m (the
# holder is 62 mm, the disk's half-diagonal 65 mm).
DISK_REACH_FROM_FLANGE_M = 0.2
# An arm with more joints than this is redundant: differential IK's
# null-space centring applies to it alone.
NON_REDUNDANT_JOINTS = 6
MODEL_SUFFIXES = (".sdf", ".urdf")
# How many more starts the start's inverse kinematics tries after its guess.
START_TRIES = 30


@dc.dataclass(frozen=True)
class ElbowRule:
    """Which joint is the elbow, and the side it bends to: the servo keeps it
    bent by ``servo.elbow_bend_deg`` at least (``servo_joint_limits``)."""

    joint: int      # index among the arm's joints
    sign: int       # -1: bent to negative angles, +1: to positive ones


@dc.dataclass(frozen=True)
class ShippedArm:
    """An arm of models/, with the defaults ``arm: {model: <name>}`` takes."""

    file: str
    base_frame: str
    flange_frame: str
    base_xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # The start; None: solved (arm_model), from q_guess_deg.
    q0_deg: tuple[float, ...] | None = None
    q_guess_deg: tuple[float, ...] | None = None
    # None: scaled from the effort limits (KP_PER_EFFORT_PER_RAD).
    kp_Nm_per_rad: tuple[float, ...] | None = None
    kd_Nms_per_rad: tuple[float, ...] | None = None
    elbow: ElbowRule | None = None
    # No point of the reference disk lies further than this from any joint
    # axis, m; None: bounded from the model (arm_model).
    lever_bound_m: float | None = None


SHIPPED_ARMS = {
    # The KUKA LBR iiwa 14 R820 (models/iiwa14.sdf) at the world origin:
    # its start holds the reference disk facing the head, its bottom-left
    # corner 60 mm to the right of and 60 mm above the target's top-right
    # corner (found by IK); the elbow is joint 4, bent negative; its reach
    # (1.3 m from the shoulder, the disk and holder under 0.2 more) bounds
    # the disk's lever at 1.6 m. Every published record was made with these.
    "iiwa14": ShippedArm(
        file="iiwa14.sdf", base_frame="iiwa_link_0", flange_frame="iiwa_link_ee",
        q0_deg=(12.1, 30.19, 4.17, -81.76, 36.31, -27.18, -35.35),
        kp_Nm_per_rad=(4000.0, 4000.0, 2500.0, 2500.0, 1000.0, 600.0, 400.0),
        kd_Nms_per_rad=(150.0, 150.0, 80.0, 80.0, 20.0, 10.0, 5.0),
        elbow=ElbowRule(joint=3, sign=-1), lever_bound_m=1.6),
    # The Universal Robots UR5e (models/ur5e.sdf) on the floor 0.25 m behind
    # the IIWA's place, turned to face the head (its base's x axis, along
    # which the stretched arm points at zero angles, away from the head):
    # its shoulder then stands 0.55 m from the flange's start, well inside
    # its 0.82 m of shoulder-to-wrist reach, for every target placement of
    # sims/paper_experiment.yaml. Elbow up (joint 3 bent positive), wrist
    # below the flange; gains scaled from its effort limits.
    "ur5e": ShippedArm(
        file="ur5e.sdf", base_frame="base", flange_frame="tool0",
        base_xyz_m=(0.25, 0.0, 0.0), base_rpy_deg=(0.0, 0.0, 0.0),
        q_guess_deg=(180.0, -60.0, 90.0, -120.0, -90.0, 0.0),
        elbow=ElbowRule(joint=2, sign=1)),
}


@dc.dataclass(frozen=True, eq=False)
class ArmModel:
    """An arm as the scenario's ``arm`` resolves it (arm_model)."""

    # What records and pages call it: the shipped arm's name, or the file's
    # stem.
    name: str
    # The shipped file (models/) or the user's path or package:// URL.
    source: str
    shipped: bool
    packages: tuple[tuple[str, str], ...]
    base_frame: str
    flange_frame: str
    X_WB: RigidTransform
    # In the order of the plant's positions.
    joints: tuple[str, ...]
    q0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    # Each joint's effort limit, Nm (inf: none given).
    effort_limits: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    # Where the gains came from, said on a trial's summary.
    gains_from: str
    elbow: ElbowRule | None
    lever_bound_m: float

    @property
    def size(self) -> int:
        return len(self.joints)

    @property
    def redundant(self) -> bool:
        return self.size > NON_REDUNDANT_JOINTS


# ---- parsing ----------------------------------------------------------------
def _parse(plant: MultibodyPlant, config: ArmConfig, collision_geometry: bool = True
           ) -> ModelInstanceIndex:
    """Adds the arm's one model to ``plant`` (unwelded): a shipped arm from its
    text (see resources.model_text), a user's from its file or URL."""
    shipped = SHIPPED_ARMS.get(config.model)
    parser = Parser(plant)
    if shipped is not None:
        return parser.AddModelsFromString(model_text(shipped.file, collision_geometry), "sdf")[0]
    _add_packages(parser.package_map(), config)
    model = config.model
    try:
        if model.startswith("package://"):
            instances = parser.AddModelsFromUrl(model)
        else:
            path = Path(model)
            if path.suffix.lower() not in MODEL_SUFFIXES:
                raise ScenarioError(
                    f"arm.model = {model!r} is neither a shipped arm ({', '.join(SHIPPED_ARMS)}) "
                    "nor an SDFormat (.sdf) or URDF (.urdf) file")
            if not path.is_file():
                where = "" if path.is_absolute() else f" (from {os.getcwd()})"
                raise ScenarioError(f"arm.model = {model!r}: no such file{where}")
            instances = parser.AddModels(str(path.resolve()))
    except RuntimeError as error:
        raise ScenarioError(f"arm.model = {model!r} does not parse: "
                            f"{_first_line(str(error))}") from None
    if len(instances) != 1:
        raise ScenarioError(f"arm.model = {model!r} holds {len(instances)} models; an arm "
                            "is one")
    return instances[0]


def _add_packages(package_map: PackageMap, config: ArmConfig) -> None:
    """arm.packages into a PackageMap (each name to its folder, made absolute)."""
    for name, folder in config.packages.items():
        if not Path(folder).is_dir():
            raise ScenarioError(f"arm.packages.{name} = {folder!r} is not a folder")
        package_map.Add(name, str(Path(folder).resolve()))


def _first_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[0][:300] if lines else text


def _joints(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list:
    """The model's joints that move (one degree of freedom each)."""
    return [plant.get_joint(j) for j in plant.GetJointIndices(instance)
            if plant.get_joint(j).num_positions() > 0]


def _actuators(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list:
    """The model's joint actuators (before Finalize() too, when the plant's
    per-model index lists are still empty)."""
    found = [plant.get_joint_actuator(JointActuatorIndex(k)) for k in range(plant.num_actuators())]
    return [a for a in found if a.model_instance() == instance]


def _base_body(plant: MultibodyPlant, instance: ModelInstanceIndex, model: str):
    """The model's one body that no joint of it carries."""
    carried, joints = set(), [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    for joint in joints:
        if joint.parent_body().index() == plant.world_body().index():
            raise ScenarioError(
                f"arm.model = {model!r} fixes itself to the world (joint {joint.name()!r}): "
                "remove that joint so that arm.base_pose places the arm")
        carried.add(joint.child_body().index())
    roots = [plant.get_body(b) for b in plant.GetBodyIndices(instance) if b not in carried]
    if len(roots) != 1:
        raise ScenarioError(f"arm.model = {model!r} has {len(roots)} bodies no joint carries "
                            f"({', '.join(b.name() for b in roots)}); an arm is one chain "
                            "from its base")
    return roots[0]


def add_arm(plant: MultibodyPlant, config: ArmConfig, arm: ArmModel,
            collision_geometry: bool = True) -> ModelInstanceIndex:
    """Parses the arm into ``plant``, welds its base where it stands and
    gives every joint an actuator (a model without one gets one added, with
    no effort limit) and the position servo's gains; call before
    Finalize()."""
    instance = _parse(plant, config, collision_geometry)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(arm.base_frame, instance),
                     arm.X_WB)
    actuators = {a.joint().name(): a for a in _actuators(plant, instance)}
    for i, name in enumerate(arm.joints):
        joint = plant.GetJointByName(name, instance)
        joint.set_default_angle(arm.q0[i])
        actuator = (actuators[name] if name in actuators
                    else plant.AddJointActuator(name, joint, arm.effort_limits[i]))
        actuator.set_controller_gains(PdControllerGains(p=arm.kp[i], d=arm.kd[i]))
    return instance


def filter_arm_collisions(plant: MultibodyPlant, scene_graph: SceneGraph,
                          instance: ModelInstanceIndex) -> None:
    """A user's arm keeps the collision geometry of its file (a shipped one is
    read without it where the scenario has none): none of it collides with
    anything (call after Finalize())."""
    inspector = scene_graph.model_inspector()
    arm = GeometrySet([g for b in plant.GetBodyIndices(instance)
                       for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(b),
                                                        Role.kProximity)])
    everything = GeometrySet(inspector.GetAllGeometryIds(Role.kProximity))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(arm).ExcludeBetween(arm, everything))


def make_arm_control_plant(config: ArmConfig, arm: ArmModel) -> MultibodyPlant:
    """The robot's own model, as its controller knows it: the arm alone,
    welded where it stands (for forward and differential kinematics)."""
    plant = MultibodyPlant(time_step=0.0)
    add_arm(plant, config, arm)
    plant.Finalize()
    return plant


# ---- resolving the scenario's arm -------------------------------------------
_resolved: dict[str, ArmModel] = {}


def arm_model(config: ArmConfig) -> ArmModel:
    """The arm ``config`` names, read and checked once (and kept: the same
    configuration, in the same working directory, with the same file,
    resolves to the same ArmModel). Raises ScenarioError, in one line, for
    a model that cannot be the arm: an unknown name or file, a model that
    is not one chain of revolute joints, a flange frame it lacks (naming
    those it has), joints without velocity limits, a list of the wrong
    length, a start it cannot reach."""
    key = _cache_key(config)
    if key not in _resolved:
        _resolved[key] = _resolve(config)
    return _resolved[key]


def _cache_key(config: ArmConfig) -> str:
    stamp = None
    path = Path(config.model)
    if config.model not in SHIPPED_ARMS and path.is_file():
        stamp = (str(path.resolve()), path.stat().st_mtime_ns)
    return json.dumps([dc.asdict(config), os.getcwd(), stamp], sort_keys=True, default=str)


def _resolve(config: ArmConfig) -> ArmModel:
    shipped = SHIPPED_ARMS.get(config.model)
    plant = MultibodyPlant(time_step=0.0)
    instance = _parse(plant, config)
    model = config.model
    base = (shipped.base_frame if shipped is not None
            else _base_body(plant, instance, model).body_frame().name())
    joints = _joints(plant, instance)
    if not joints:
        raise ScenarioError(f"arm.model = {model!r} has no joint that moves")
    for joint in joints:
        if not isinstance(joint, RevoluteJoint):
            raise ScenarioError(f"arm.model = {model!r}: joint {joint.name()!r} is a "
                                f"{joint.type_name()} joint; the arm's joints are revolute")
    flange = config.flange_frame or (shipped.flange_frame if shipped is not None else None)
    every = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    if flange is None:
        parents = {j.parent_body().index() for j in every}
        ends = [j.child_body() for j in every if j.child_body().index() not in parents]
        if len(ends) != 1:
            raise ScenarioError(f"arm.model = {model!r} has {len(ends)} chain ends "
                                f"({', '.join(b.name() for b in ends)}): name one "
                                "arm.flange_frame")
        flange = ends[0].body_frame().name()
    if not plant.HasFrameNamed(flange, instance):
        # (Less the frames Drake makes for the joints' own use.)
        of_joints = {f.index() for j in every for f in (j.frame_on_parent(), j.frame_on_child())
                     if not f.is_body_frame()}
        frames = sorted({plant.get_frame(f).name() for f in plant.GetFrameIndices(instance)
                         if f not in of_joints} - {"", "__model__"})
        raise ScenarioError(f"arm.flange_frame = {flange!r} is not a frame of "
                            f"{model!r} (its frames: {', '.join(frames)})")
    xyz, rpy = ((config.base_pose.xyz_m, config.base_pose.rpy_deg) if config.base_pose
                else (shipped.base_xyz_m, shipped.base_rpy_deg) if shipped is not None
                else ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    X_WB = RigidTransform(RollPitchYaw(np.radians(rpy)), np.asarray(xyz, float))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(base, instance), X_WB)
    plant.Finalize()
    joints = sorted(joints, key=lambda j: j.position_start())
    _check_one_chain(plant, instance, joints, flange, model)
    names = tuple(j.name() for j in joints)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    v_max = plant.GetVelocityUpperLimits()
    if not np.all(np.isfinite(v_max)):
        missing = names[int(np.flatnonzero(~np.isfinite(v_max))[0])]
        raise ScenarioError(f"arm.model = {model!r}: joint {missing!r} has no velocity limit "
                            "(the servo's moves are timed by them)")
    a_max = plant.GetAccelerationUpperLimits()
    a_max = np.where(np.isfinite(a_max), a_max, DEFAULT_ACCELERATION_RAD_S2)
    effort = _effort_limits(plant, instance, config, names)
    kp, kd, gains_from = _gains(config, shipped, names, effort)
    elbow = shipped.elbow if shipped is not None else None
    q0 = _start(plant, config, shipped, flange, names, lower, upper)
    lever = (shipped.lever_bound_m if shipped is not None and shipped.lever_bound_m
             else lever_bound_m(plant, joints, plant.GetFrameByName(flange, instance)))
    return ArmModel(
        name=config.model if shipped is not None else Path(model.split("/")[-1]).stem,
        source=shipped.file if shipped is not None else model, shipped=shipped is not None,
        packages=tuple(sorted(config.packages.items())), base_frame=base, flange_frame=flange,
        X_WB=X_WB, joints=names, q0=q0, lower=lower, upper=upper, velocity_limits=v_max,
        acceleration_limits=a_max, effort_limits=effort, kp=kp, kd=kd, gains_from=gains_from,
        elbow=elbow, lever_bound_m=lever)


def _check_one_chain(plant, instance, joints, flange: str, model: str) -> None:
    """Every moving joint lies on the chain from the base to the flange."""
    on_chain = set()
    body = plant.GetFrameByName(flange, instance).body()
    inboard = {j.child_body().index(): j for j in
               (plant.get_joint(i) for i in plant.GetJointIndices(instance))}
    while body.index() in inboard:
        joint = inboard[body.index()]
        on_chain.add(joint.name())
        body = joint.parent_body()
    off = [j.name() for j in joints if j.name() not in on_chain]
    if off:
        raise ScenarioError(f"arm.model = {model!r}: joint {off[0]!r} is not on the chain from "
                            f"the base to the flange ({flange!r}); the arm's joints are that "
                            "chain's")


def _list(values, n: int, key: str, model: str) -> np.ndarray:
    if len(values) != n:
        raise ScenarioError(f"arm.{key} has {len(values)} values; {model!r} has {n} joints")
    return np.asarray(values, float)


def _effort_limits(plant, instance, config: ArmConfig, names: tuple[str, ...]) -> np.ndarray:
    """Each joint's effort limit, Nm: its actuator's, or for a URDF joint
    without one (Drake makes actuators of transmissions alone) the
    ``<limit effort>`` its file gives; inf where neither says."""
    effort = {a.joint().name(): a.effort_limit() for a in _actuators(plant, instance)}
    path = _model_file(config)
    if path is not None and path.suffix.lower() == ".urdf" and len(effort) < len(names):
        for joint in ElementTree.parse(path).getroot().iter("joint"):
            limit = joint.find("limit")
            value = float(limit.get("effort", 0)) if limit is not None else 0.0
            if joint.get("name") not in effort and value > 0:
                effort[joint.get("name")] = value
    return np.array([effort.get(name, math.inf) for name in names])


def _model_file(config: ArmConfig) -> Path | None:
    """A user's model file (a package:// URL resolved through arm.packages)."""
    if config.model in SHIPPED_ARMS:
        return None
    if config.model.startswith("package://"):
        packages = PackageMap()
        _add_packages(packages, config)
        return Path(packages.ResolveUrl(config.model))
    return Path(config.model)


def _gains(config: ArmConfig, shipped: ShippedArm | None, names: tuple[str, ...],
           limits: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    n = len(names)
    if config.kp_Nm_per_rad is not None or config.kd_Nms_per_rad is not None:
        if config.kp_Nm_per_rad is None or config.kd_Nms_per_rad is None:
            raise ScenarioError("arm.kp_Nm_per_rad and arm.kd_Nms_per_rad are given together")
        return (_list(config.kp_Nm_per_rad, n, "kp_Nm_per_rad", config.model),
                _list(config.kd_Nms_per_rad, n, "kd_Nms_per_rad", config.model), "the scenario")
    if shipped is not None and shipped.kp_Nm_per_rad is not None:
        return (np.array(shipped.kp_Nm_per_rad), np.array(shipped.kd_Nms_per_rad),
                f"{config.model}'s own")
    if np.all(np.isfinite(limits)) and np.all(limits > 0):
        kp = KP_PER_EFFORT_PER_RAD * limits
        return kp, KD_PER_KP_S * kp, "scaled from the joints' effort limits"
    return (np.full(n, DEFAULT_KP_NM_PER_RAD), np.full(n, DEFAULT_KD_NMS_PER_RAD),
            "one gain for all joints (the model gives no effort limits)")


# The IIWA's start, where any other arm's flange starts (arm_model), and
# its flange there.
def iiwa_start_flange_pose() -> RigidTransform:
    """The IIWA's flange at its shipped start, in the world."""
    iiwa = arm_model(ArmConfig())
    plant = make_arm_control_plant(ArmConfig(), iiwa)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, iiwa.q0)
    return plant.GetFrameByName(iiwa.flange_frame).CalcPoseInWorld(context)


def _start(plant, config: ArmConfig, shipped: ShippedArm | None, flange: str,
           names: tuple[str, ...], lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The start: the scenario's q0_deg, the shipped arm's, or the joint
    angles (nearest the shipped arm's guess, or mid-range) that put the
    flange where the IIWA's start puts it."""
    n = len(names)
    if config.q0_deg is not None:
        q0 = np.radians(_list(config.q0_deg, n, "q0_deg", config.model))
    elif shipped is not None and shipped.q0_deg is not None:
        q0 = np.radians(shipped.q0_deg)
    else:
        goal = iiwa_start_flange_pose()
        guess = (np.radians(shipped.q_guess_deg) if shipped is not None
                 and shipped.q_guess_deg is not None
                 else np.where(np.isfinite(lower) & np.isfinite(upper), (lower + upper) / 2, 0.0))
        frame = plant.GetFrameByName(flange)
        ik = InverseKinematics(plant)
        ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(),
                                 goal.translation() - 1e-6, goal.translation() + 1e-6)
        ik.AddOrientationConstraint(plant.world_frame(), goal.rotation(), frame,
                                    RotationMatrix(), 1e-6)
        ik.prog().AddQuadraticErrorCost(np.eye(n), guess, ik.q())
        # From the guess, then from starts drawn (the same every time) across
        # the joints' ranges: a local solver may miss from any one of them.
        rng = np.random.default_rng(0)
        span_lo, span_hi = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
        for start in [guess, *rng.uniform(span_lo, span_hi, size=(START_TRIES, n))]:
            result = Solve(ik.prog(), start)
            if result.is_success():
                break
        if not result.is_success():
            p = ", ".join(f"{x:.3f}" for x in goal.translation())
            raise ScenarioError(
                f"arm.model = {config.model!r} cannot put its flange where the IIWA's start "
                f"puts it ([{p}] m, facing the head) from where it stands: move "
                "arm.base_pose, or give arm.q0_deg")
        q0 = result.GetSolution(ik.q())
    outside = np.flatnonzero((q0 < lower - 1e-9) | (q0 > upper + 1e-9))
    if outside.size:
        i = int(outside[0])
        raise ScenarioError(
            f"arm.q0_deg[{i}] = {np.degrees(q0[i]):.6g} is outside {names[i]}'s limits "
            f"[{np.degrees(lower[i]):.6g}, {np.degrees(upper[i]):.6g}] deg")
    return q0


def lever_bound_m(plant: MultibodyPlant, joints: list, flange) -> float:
    """A bound on how far any point of the reference disk lies from any of
    the arm's joint axes, m: the longest path, from a joint's origin through
    the origins of the joints after it to the flange (each leg fixed in one
    link), plus DISK_REACH_FROM_FLANGE_M."""
    context = plant.CreateDefaultContext()
    points = [j.frame_on_child().CalcPoseInWorld(context).translation() for j in joints]
    points.append(flange.CalcPoseInWorld(context).translation())
    legs = [float(np.linalg.norm(b - a)) for a, b in zip(points, points[1:])]
    return max(sum(legs[i:]) for i in range(len(legs))) + DISK_REACH_FROM_FLANGE_M


# ---- what the servo keeps the arm inside ------------------------------------
def servo_joint_limits(arm: ArmModel, servo: ServoConfig, more_bend_deg: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The joint bounds differential IK keeps the arm inside, and a trial's
    start and goal are solved inside: ``servo.joint_margin_deg`` inside each
    joint's limits, the elbow (where the arm has an elbow rule) bent by
    ``servo.elbow_bend_deg`` (plus ``more_bend_deg``) at least to its side."""
    margin = np.radians(servo.joint_margin_deg)
    lower, upper = arm.lower + margin, arm.upper - margin
    if arm.elbow is not None:
        e, bend = arm.elbow.joint, np.radians(servo.elbow_bend_deg + more_bend_deg)
        if arm.elbow.sign < 0:
            upper[e] = min(upper[e], -bend)
        else:
            lower[e] = max(lower[e], bend)
    return lower, upper


def checked_arm(scenario) -> ArmModel:
    """The scenario's arm (arm_model), its start checked against the servo's
    elbow rule (check_arm_start): ScenarioError, in one line, if it cannot
    be the arm."""
    arm = arm_model(scenario.arm)
    check_arm_start(arm, scenario.servo)
    return arm


def check_arm_start(arm: ArmModel, servo: ServoConfig) -> None:
    """The arm's start bends its elbow beyond ``servo.elbow_bend_deg`` to the
    elbow's side (ScenarioError otherwise)."""
    if arm.elbow is None:
        return
    e, side = arm.elbow.joint, arm.elbow.sign
    q = float(np.degrees(arm.q0[e]))
    if side * q < servo.elbow_bend_deg:
        raise ScenarioError(
            f"servo.elbow_bend_deg = {servo.elbow_bend_deg} must be a bend that the arm's start "
            f"elbow ({arm.joints[e]}: {q:.6g} deg) goes beyond, to the "
            f"{'negative' if side < 0 else 'positive'} side")
