"""One seeded trial: the paper's task from a randomised start, scored against
ground truth. A trial is a pure function of (scenario, seed)."""

from __future__ import annotations

import dataclasses as dc
import time
from collections import OrderedDict

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.math import SpatialVelocity
from pydrake.solvers import Solve
from pydrake.systems.framework import Context, EventStatus

# The trial Diagram is wired in diagram.py; build_trial is named here too,
# beside run_trial, as the one place a trial is made and run.
from activeeye_drake.diagram import Trial, build_trial, initial_memory, target_trail  # noqa: F401
from activeeye_drake.rig.arms import servo_joint_limits
from activeeye_drake.referee.ground_truth import (frame_position_in_world, teach_pendant_error_m,
                                                  true_jacobian)
from activeeye_drake.views.overlay import write_camera_images
from activeeye_drake.referee.paper import final_check, sensor_one_pixel_error_mm
from activeeye_drake.views.video import write_video
from activeeye_drake.scenario import MountingImperfections
from activeeye_drake.rig.scene import imperfection_transform
from activeeye_drake.servo import DONE, FAILED, TIMEOUT, Memory
from activeeye_drake.referee.pursuit import pursuit_errors, pursuit_summary
from activeeye_drake.servo.protocol import CONTACT, FINAL_STAGE, NOT_HELD, PURSUIT_STAGE, Failure
from activeeye_drake.timing import trial_breakdown

# How many target poses, and reference starts, a seed may draw before giving up.
START_DRAWS = 20
# A trial's start and goal keep the elbow this much more bent than
# servo.elbow_bend_deg, degrees.
START_ELBOW_MARGIN_DEG = 10.0


@dc.dataclass(frozen=True)
class TrialSetup:
    """What a seed drew."""

    X_W_target: RigidTransform
    q0: np.ndarray
    imperfections: MountingImperfections
    p_W_reference_start: np.ndarray
    seed: int = 0
    # How many target poses and reference starts were drawn before these
    # (1 each when the first ones served).
    target_draws: int = 1
    start_draws: int = 1
    # The starts drawn again: (p_W of the reference corner, why), why being
    # "unreachable" or "touching".
    rejected_starts: tuple = ()


def draw_setup(trial: Trial, seed: int) -> TrialSetup:
    """The seed's random target pose, reference start (solved by IK) and head
    imperfections: the one place a trial's randomness enters."""
    scenario = trial.scenario
    r = scenario.trial.randomization
    rng = np.random.default_rng(seed)
    nominal = scenario.target_disk_pose
    rig_plant = trial.rig.plant
    context = rig_plant.CreateDefaultContext()

    def draw_target() -> tuple[RigidTransform, np.ndarray]:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        tilt = np.radians(rng.uniform(0.0, r.target_tilt_range_deg))
        R_turn = RotationMatrix(RollPitchYaw(np.radians(nominal.rpy_deg))) @ \
            RotationMatrix(_axis_angle(axis, tilt))
        X_W_target = RigidTransform(R_turn, np.array(nominal.xyz_m)
                                    + rng.uniform(-1, 1, 3) * r.target_position_range_m)
        rig_plant.SetFreeBodyPose(context, rig_plant.GetBodyByName("target_disk"), X_W_target)
        return X_W_target, rig_plant.GetFrameByName("target_corner").CalcPoseInWorld(
            context).translation()

    # A target whose corner the arm cannot bring the reference corner to
    # (inside the bounds it servoes in) is drawn again.
    for target_draws in range(1, START_DRAWS + 1):
        X_W_target, p_target_corner = draw_target()
        if _reference_pose_or_none(trial, p_target_corner) is not None:
            break
    else:
        raise RuntimeError(f"no arm pose reaches any of {START_DRAWS} target corners drawn "
                           f"for seed {seed}")

    def draw_start():
        distance = rng.uniform(*r.reference_distance_m)
        elevation = np.radians(rng.uniform(*r.reference_elevation_deg))
        if r.reference_azimuth_deg:
            azimuth = np.radians(rng.uniform(*r.reference_azimuth_deg))
            return p_target_corner + distance * np.array(
                [-np.sin(azimuth) * np.cos(elevation), np.cos(azimuth) * np.cos(elevation),
                 np.sin(elevation)])
        side = rng.choice([-1.0, 1.0])
        return p_target_corner + distance * np.array(
            [0.0, side * np.cos(elevation), np.sin(elevation)])

    p_start = draw_start()
    # The head's own imperfections (head.imperfections), plus what this seed
    # draws within trial.randomization's ranges.
    base = scenario.head.imperfections
    imperfections = MountingImperfections(
        cyclotorsion_deg=base.cyclotorsion_deg + rng.uniform(-1, 1) * r.cyclotorsion_deg,
        tilt_difference_deg=base.tilt_difference_deg
        + rng.uniform(-1, 1) * r.tilt_difference_deg,
        vertical_offset_mm=base.vertical_offset_mm + rng.uniform(-1, 1) * r.vertical_offset_mm,
        focal_mismatch=base.focal_mismatch + rng.uniform(-1, 1) * r.focal_mismatch)
    # A start the arm cannot reach inside the bounds it servoes in
    # (servo_joint_limits), or, drawn all round (reference_azimuth_deg), one
    # whose disk would touch the target, is drawn again from the same
    # generator; none in START_DRAWS is an error. Drawn all round, a start
    # is checked for contact in one rig context.
    rig_context = trial.rig.diagram.CreateDefaultContext() if r.reference_azimuth_deg else None
    rejected = []
    for start_draws in range(1, START_DRAWS + 1):
        q0 = _reference_pose_or_none(trial, p_start)
        if q0 is None:
            rejected.append((p_start, "unreachable"))
        elif r.reference_azimuth_deg and _disks_touch(trial, rig_context, X_W_target, q0):
            rejected.append((p_start, "touching"))
        else:
            break
        p_start = draw_start()
    else:
        raise RuntimeError(f"no arm pose reaches any of {START_DRAWS} reference starts "
                           f"drawn for seed {seed}")
    return TrialSetup(X_W_target=X_W_target, q0=q0, imperfections=imperfections,
                      p_W_reference_start=p_start, seed=seed, target_draws=target_draws,
                      start_draws=start_draws, rejected_starts=tuple(rejected))


def _reference_pose_or_none(trial: Trial, p_W_corner: np.ndarray) -> np.ndarray | None:
    """:func:`_solve_reference_start`'s joint angles, or None where the arm
    cannot put the reference corner there."""
    try:
        return _solve_reference_start(trial, p_W_corner)
    except RuntimeError:
        return None


def _disks_touch(trial: Trial, context: Context, X_W_target: RigidTransform,
                 q0: np.ndarray) -> bool:
    """Whether the reference disk held at ``q0`` would touch the target disk
    (``context``: one of the rig's Diagram, overwritten)."""
    rig = trial.rig
    plant_context = rig.diagram.GetMutableSubsystemContext(rig.plant, context)
    rig.plant.SetFreeBodyPose(plant_context, rig.plant.GetBodyByName("target_disk"), X_W_target)
    rig.plant.SetPositions(plant_context, rig.models.arm, q0)
    return bool(rig.diagram.GetOutputPort("contact").Eval(context))


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


# A seed draws the same start in every cell of a campaign (the draws depend
# on neither the head nor the focal length), so a worker meets the same IK
# problems again: their answers are kept (SNOPT gives the same answer to the
# same program, so nothing else changes), up to this many.
_STARTS_KEPT = 4096
_starts: OrderedDict = OrderedDict()


def _solve_reference_start(trial: Trial, p_W_corner: np.ndarray) -> np.ndarray:
    """Joint angles that put the reference corner at ``p_W_corner`` with the
    reference disk facing the head (its frame aligned with the world)."""
    X_E_corner, X_E_disk = trial.reference_in_flange
    arm = trial.arm_model
    lower, upper = servo_joint_limits(arm, trial.scenario.servo)
    key = (arm.name, arm.X_WB.GetAsMatrix34().tobytes(), *(np.asarray(a, float).tobytes() for a in (
        p_W_corner, arm.q0, lower, upper, X_E_corner.GetAsMatrix34(),
        X_E_disk.GetAsMatrix34())))
    if key not in _starts:
        try:
            _starts[key] = _solved_reference_start(trial, p_W_corner, X_E_corner, X_E_disk)
        except RuntimeError as error:
            _starts[key] = error
        if len(_starts) > _STARTS_KEPT:
            _starts.popitem(last=False)
    answer = _starts[key]
    if isinstance(answer, RuntimeError):
        raise answer
    return answer.copy()


def _solved_reference_start(trial: Trial, p_W_corner: np.ndarray, X_E_corner: RigidTransform,
                            X_E_disk: RigidTransform) -> np.ndarray:
    plant, arm = trial.control_plant, trial.arm_model
    flange = plant.GetFrameByName(arm.flange_frame)
    ik = InverseKinematics(plant)
    p = X_E_corner.translation()
    ik.AddPositionConstraint(flange, p, plant.world_frame(), p_W_corner - 1e-6,
                             p_W_corner + 1e-6)
    ik.AddOrientationConstraint(plant.world_frame(), RotationMatrix(), flange,
                                X_E_disk.rotation(), 1e-6)
    q_nominal = arm.q0
    # Inside the bounds the servo keeps the arm in, with room to servo: the
    # elbow START_ELBOW_MARGIN_DEG more bent than differential IK allows, so
    # that probing steps from here do not stop at its bound.
    lower, upper = servo_joint_limits(arm, trial.scenario.servo, START_ELBOW_MARGIN_DEG)
    ik.prog().AddBoundingBoxConstraint(lower, upper, ik.q())
    ik.prog().AddQuadraticErrorCost(np.eye(arm.size), q_nominal, ik.q())
    ik.prog().SetInitialGuess(ik.q(), q_nominal)
    result = Solve(ik.prog())
    if not result.is_success():
        raise RuntimeError(f"no arm pose puts the reference corner at {p_W_corner}")
    return result.GetSolution(ik.q())


def set_up_context(trial: Trial, context: Context, setup: TrialSetup) -> None:
    """Writes a drawn set-up into a trial context."""
    rig = trial.rig
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"), setup.X_W_target)
    if rig.target_stage is not None:
        stage = rig.target_stage
        stage_context = stage.GetMyMutableContextFromRoot(context)
        stage.SetStart(stage_context, setup.X_W_target)
        plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"),
                              stage.pose_at(stage_context, 0.0))
        plant.SetFreeBodySpatialVelocity(
            plant_context, plant.GetBodyByName("target_disk"),
            SpatialVelocity(np.zeros(3), trial.scenario.target_motion.velocity_m_s(0.0)))
    q_arm = setup.q0
    if trial.arm_effects is not None:
        q_arm = trial.arm_effects.SetUp(trial.arm_effects.GetMyMutableContextFromRoot(context),
                                        setup.seed, setup.q0)
    plant.SetPositions(plant_context, rig.models.arm, q_arm)
    if trial.diff_ik is not None:
        trial.diff_ik.SetPositions(trial.diff_ik.GetMyMutableContextFromRoot(context), setup.q0)
    X_T_shift, X_C_turn = imperfection_transform(setup.imperfections)
    right = rig.cameras["right_camera"]
    right_context = right.GetMyMutableContextFromRoot(context)
    X_TC = plant.GetFrameByName("camera_optical", rig.models.pan_tilt["right_camera"]) \
        .GetFixedPoseInBodyFrame()
    right.SetMountPose(right_context, X_T_shift @ X_TC @ X_C_turn)
    rig.lenses["right_camera"].SetFocalScale(
        rig.lenses["right_camera"].GetMyMutableContextFromRoot(context),
        1.0 + setup.imperfections.focal_mismatch)
    for system in (*rig.trackers.values(), *rig.cameras.values()):
        system.SetSeed(system.GetMyMutableContextFromRoot(context), setup.seed)
    memory = initial_memory(trial.controller, rig, trial.control_plant, setup.q0)
    trial.supervisor.set_memory(trial.supervisor.GetMyMutableContextFromRoot(context), memory)


def supervisor_memory(trial: Trial, context: Context) -> Memory:
    return trial.supervisor.GetOutputPort("memory").Eval(
        trial.supervisor.GetMyContextFromRoot(context))


def run_trial(trial: Trial, seed: int, on_context=None, during=None,
              images_dir=None, video_path=None) -> dict:
    """Runs one seeded trial to its end and returns its record (JSON-ready).

    ``on_context(trial, context)``, if given, may alter the context after the
    set-up, and ``during(trial, context)`` is called every 0.1 s of simulated
    time, between simulator advances, and may alter the context then (tests
    use them to make failures happen). The supervisor stops the simulator
    ``servo.rest_s`` after the servo ends (the error is measured with the arm
    at rest). ``video_path`` (.mp4 or .gif) needs a trial built with
    ``video=True``."""
    wall_start = time.perf_counter()
    timing = trial.timing
    timing.reset()
    scenario = trial.scenario
    setup = draw_setup(trial, seed)
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, setup)
    if on_context is not None:
        on_context(trial, context)
    jacobian_trace = []
    end = scenario.trial.max_sim_time_s
    setup_s = time.perf_counter() - wall_start
    advance_start = time.perf_counter()
    rest_resets = trial.motion.advance(
        trial, seed, context, end, lambda root: _trace_jacobian(trial, root, jacobian_trace),
        during)
    advance_s = time.perf_counter() - advance_start
    memory = supervisor_memory(trial, context)
    if images_dir is not None:
        write_camera_images(trial.rig, context, images_dir, target_trail(trial.rig))
    if video_path is not None:
        write_video(trial.look_recorder.frames, video_path)
    capture_log = trial.capture_log.GetOutputPort("log").Eval(
        trial.capture_log.GetMyContextFromRoot(context))
    record = trial_record(trial, context, seed, setup, memory, dict(capture_log.entries))
    record["solver_rest_resets"] = rest_resets
    # [t s, |J - J_true| / |J_true|] after each learning step (a diagnostic:
    # J_true is the ground truth's, which the method never sees).
    record["jacobian_trace"] = [[t, error] for t, _, error in jacobian_trace]
    wall_s = time.perf_counter() - wall_start
    record.update(
        wall_time_s=wall_s, timing_s=trial_breakdown(timing, setup_s, advance_s, wall_s),
        render_calls=int(timing.counters.get("render_calls", 0)),
        pixels_rendered=int(timing.counters.get("pixels_rendered", 0)))
    return record


def _trace_jacobian(trial: Trial, root_context: Context, trace: list) -> EventStatus:
    """A Simulator monitor: after each step in which the Jacobian estimator
    learned, J's error against the ground truth's where the corners are
    (the arm holds still while a step is learned). ``trace`` gets
    ``(t s when it learned, learning step, relative error)``."""
    estimator = trial.jacobian_estimator
    model = estimator.model(estimator.GetMyContextFromRoot(root_context))
    if model.estimate is not None and (not trace or trace[-1][1] < model.learned):
        J_true = true_jacobian(trial.rig, root_context)
        error = float(np.linalg.norm(model.estimate.J - J_true) / np.linalg.norm(J_true))
        trace.append((model.time_s, model.learned, error))
    return EventStatus.Succeeded()


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def judge_final_contact(contact: str, error_mm: np.ndarray,
                        bound_mm: np.ndarray) -> tuple[bool, Failure | None, str | None]:
    """(converged, failure, goal contact) of a trial whose servo finished
    with the disks touching in its final move: the goal's own contact where
    it ends inside the one-pixel bound on every axis (the goal's corners
    coincide, so sharp corners touch at it and an error the bound allows
    presses one disk into the other), a contact failure outside it."""
    if np.all(np.abs(error_mm) <= bound_mm):
        return True, None, contact
    return False, Failure(CONTACT, f"{contact} in the final move, ending outside the "
                                   "one-pixel bound"), None


def pursuit_record(trial: Trial, context: Context, memory: Memory, bound_mm) -> dict:
    """What a trial with a moving target or a pursuit adds to its record
    (nothing for the paper's task): ``target_motion`` (described),
    ``target_path`` ([t s, x, y, z m] of the target corner),
    ``pursuit_path`` ([t s, ex, ey, ez mm]: the reference corner's error
    against the point it is held at, the target corner plus the approach
    offset) every trial.pursuit_sample_s, and ``pursuit``: the hold's
    statistics (:func:`~activeeye_drake.referee.pursuit.pursuit_summary`,
    from the pursuit's start to the final move's; None where it never began)."""
    log_system = trial.rig.ground_truth_log
    if log_system is None:
        return {}
    scenario = trial.scenario
    samples = log_system.GetOutputPort("log").Eval(
        log_system.GetMyContextFromRoot(context)).samples
    times = np.array([sample[0] for sample in samples])
    p_ref = np.array([sample[1] for sample in samples]).reshape(-1, 3)
    p_tgt = np.array([sample[2] for sample in samples]).reshape(-1, 3)
    offset = np.array([0.0, 0.0, scenario.servo.approach_offset_m])
    errors = pursuit_errors(p_ref, p_tgt, offset)
    starts = {stage: start for stage, start in reversed(memory.stage_log)}
    pursuit = None
    if PURSUIT_STAGE in starts:
        end_s = next((start for stage, start in memory.stage_log
                      if start > starts[PURSUIT_STAGE] and stage in (FINAL_STAGE, FAILED)),
                     context.get_time())
        pursuit = pursuit_summary(times, errors, p_ref - offset, p_tgt, starts[PURSUIT_STAGE],
                                  end_s, scenario.trial.pursuit_sample_s)
        # The looks the hold took, and so the loop's period there.
        pursuit.update(looks=memory.pursuit_looks,
                       look_period_s=(pursuit["held_s"] / memory.pursuit_looks
                                      if memory.pursuit_looks else None))
    return dict(target_motion=dict(tag=type(scenario.target_motion).__name__,
                                   **dc.asdict(scenario.target_motion),
                                   described=scenario.target_motion.describe()),
                pursuit_s=scenario.trial.pursuit_s,
                target_path=np.column_stack([times, p_tgt]).round(7).tolist(),
                pursuit_path=np.column_stack([times, 1000.0 * errors]).round(5).tolist(),
                pursuit=pursuit)


def judge_pursuit(pursuit: dict, bound_mm) -> tuple[bool, Failure | None]:
    """(converged, failure) of a trial that finished its pursuit: held when
    the error's RMS over the hold lies inside the one-pixel bound on every axis."""
    rms = pursuit["rms_mm"]
    if rms is None:
        return False, Failure(NOT_HELD, "no ground-truth sample inside the hold")
    outside = [axis for axis, r, b in zip("XYZ", rms, bound_mm) if r > b]
    if not outside:
        return True, None
    return False, Failure(NOT_HELD, "RMS over the hold " + ", ".join(
        f"{a} {r:.2f} mm" for a, r in zip("XYZ", rms)) + " outside the one-pixel bound ("
        + ", ".join(f"{b:.2f}" for b in bound_mm) + " mm)")


def trial_record(trial: Trial, context: Context, seed: int, setup: TrialSetup, memory: Memory,
                 left_focal_by_frame_time: dict) -> dict:
    """The record of an ended trial, scored against ground truth (its wall
    time and breakdown are added by :func:`run_trial`)."""
    rig = trial.rig
    p_ref = frame_position_in_world(rig, context, "reference_corner")
    p_tgt = frame_position_in_world(rig, context, "target_corner")
    plant_context = rig.plant.GetMyContextFromRoot(context)
    X_T = rig.plant.GetFreeBodyPose(plant_context, rig.plant.GetBodyByName("target_disk"))
    if memory.stage == DONE:
        converged, failure = True, None
    elif memory.stage == FAILED:
        converged, failure = False, memory.failure
    else:
        converged, failure = False, Failure(TIMEOUT, f"trial still in stage {memory.stage}")
    zooms = []
    for z in memory.zooms:
        before = left_focal_by_frame_time.get(z.get("start_s"))
        after = left_focal_by_frame_time.get(z.get("end_s"))
        zooms.append(dict(from_mm=z["from_mm"], to_mm=z["to_mm"],
                          k_measured=z.get("k_measured"),
                          k_true=(after / before) if before and after else None))
    stage_times = {}
    log = memory.stage_log + [("end", context.get_time())]
    for (stage, start), (_, end) in zip(log[:-1], log[1:]):
        stage_times[stage] = stage_times.get(stage, 0.0) + end - start
    servo = trial.scenario.servo
    learns = type(servo.controller).learns_jacobian
    # What the lens and the head did, which the trial is scored by: the left
    # lens's focal length at the last frame, and whether the head fixated.
    final_focal = (left_focal_by_frame_time[max(left_focal_by_frame_time)]
                   if left_focal_by_frame_time else None)
    fixated = any(stage == "fixate" for stage, _ in memory.stage_log)
    # The error one pixel of this sensor causes at the focal length the lens
    # ended at (the configured one if no frame was taken), which pages and
    # the goal's contact judge the trial by.
    bound_mm = sensor_one_pixel_error_mm(final_focal or servo.final_focal_length_mm,
                                         trial.scenario.sensor)
    error_m = p_ref - p_tgt
    goal_contact = None
    if converged and memory.final_contact:
        converged, failure, goal_contact = judge_final_contact(
            memory.final_contact, error_m * 1000.0, bound_mm)
    paths = pursuit_record(trial, context, memory, bound_mm)
    if converged and paths.get("pursuit") is not None:
        converged, failure = judge_pursuit(paths["pursuit"], bound_mm)
    summary = trial.controller.summary(memory.controller)
    jacobian_error = None
    if summary.J is not None:
        J_true = true_jacobian(rig, context)
        jacobian_error = float(np.linalg.norm(summary.J - J_true) / np.linalg.norm(J_true))
    return dict(
        # The cell's configuration (campaign keys and pages group by it) ...
        seed=seed, focal_mm=servo.final_focal_length_mm, fixate=servo.fixate,
        active_head=servo.active_head, wide_search=summary.wide_search,
        # ... and what happened: the focal length the lens ended at, mm, and
        # whether the head fixated the target.
        final_focal_mm=final_focal, fixated=fixated,
        # The level it ran at (levels.Level.name).
        level=trial.level.name,
        # The control law, as campaigns and reports name it, and whether it
        # learns its Jacobian (an estimator's); a law that learns none has
        # no estimator in its record.
        method=servo.controller.method_name(),
        # How the executor ran it: "look_and_move" (settled before each
        # look) or "continuous" (servo.continuous).
        executor="continuous" if servo.continuous else "look_and_move",
        learns_jacobian=learns,
        estimator=summary.estimator if learns else None,
        # What pages call it: its tag, and the fields set away from their defaults.
        estimator_name=trial.scenario.servo.estimator.name() if learns else None,
        estimator_tag=type(trial.scenario.servo.estimator).__name__ if learns else None,
        converged=converged,
        # Why it failed: for people, and as its code and detail.
        **(dict(reason="", failure=None) if failure is None else failure.record()),
        iterations=summary.iterations,
        looks=memory.looks, sim_time_s=context.get_time(),
        # Looks validation refused, by reason (confirmed: a refused look's
        # change seen again and believed).
        rejected_looks=dict(memory.validation.rejected),
        # Each time the servo searched again after the head moved behind its
        # back, or the target left the view, why.
        recoveries=list(summary.recoveries),
        error_mm=(error_m * 1000.0).tolist(),
        one_pixel_bound_mm=bound_mm.tolist(),
        # The disks touching in the final move, as the goal has them
        # (judge_final_contact), and when (None: they did not, or it failed).
        goal_contact=(None if goal_contact is None
                      else dict(detail=goal_contact, time_s=memory.final_contact_s)),
        # The same error as the paper read it: by hand, with a teach pendant,
        # the rounded corners touching (teach_pendant.py), mm.
        error_paper_mm=(teach_pendant_error_m(rig, context) * 1000.0).tolist(),
        # The arm (rig/arms.py) and where its joints ended, rad.
        arm=trial.arm_model.name,
        q_arm=rig.plant.GetPositions(plant_context, rig.models.arm).tolist(),
        X_W_target=dict(xyz=X_T.translation().tolist(),
                        rpy=RollPitchYaw(X_T.rotation()).vector().tolist()),
        p_W_reference_corner=p_ref.tolist(), p_W_target_corner=p_tgt.tolist(),
        p_W_reference_start=np.asarray(setup.p_W_reference_start).tolist(),
        draws=dict(target=setup.target_draws, start=setup.start_draws,
                   rejected_starts=[dict(p_W=np.asarray(p).tolist(), why=why)
                                    for p, why in setup.rejected_starts]),
        k_measured=[z["k_measured"] for z in zooms], k_true=[z["k_true"] for z in zooms],
        jacobian_condition=summary.jacobian_condition,
        # |J_estimated - J_true| / |J_true| at the end (a diagnostic only: J_true
        # is the ground-truth projection's, which the method never sees).
        jacobian_error=jacobian_error,
        # When trial.head_turn turned the head behind the method's back, s.
        head_turn_s=(None if trial.head_turn is None else _finite_or_none(
            trial.head_turn.turned_at_s(trial.head_turn.GetMyContextFromRoot(context)))),
        # The pseudo-image seen after the final move (feedback was off), px,
        # and what it says against the one-pixel bound (paper.final_check):
        # a trial that converged with its corners seen apart says so.
        final_u=None if summary.final_u is None else summary.final_u.tolist(),
        final_check=final_check(summary.final_u) if converged else None,
        stage_time_s=stage_times,
        imperfections=dc.asdict(setup.imperfections),
        # A moving target or a pursuit: the target's motion, the ground
        # truth over time and the hold's statistics (pursuit_record).
        **paths)
