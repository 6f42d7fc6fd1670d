"""The faults a real rig has, each made to happen and named: a tracker that
outputs NaN or inf, a camera that delivers no frames, a lens that stops short
of its command, and the disks touching."""

import dataclasses as dc

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform, RollPitchYaw

import activeeye_drake.systems.tracker as tracker_module
from activeeye_drake.scenario import load_scenario
from activeeye_drake.servo import CONTACT, LENS_SHORT, LOST_TRACK, NO_FRAMES, NON_FINITE, Look
from activeeye_drake.servo.protocol import DISKS_TOUCHING
from activeeye_drake.rig.task_contact import (bounding_radius_m, displacement_bound_m,
                                              name_task_contact)
from activeeye_drake.trial import build_trial, run_trial, supervisor_memory

PROJECTED = "{sensor: {fidelity: projected}}"


@pytest.fixture(scope="module")
def trial():
    return build_trial(load_scenario(scenario_text=PROJECTED))


@pytest.fixture(scope="module")
def zooming_trial():
    return build_trial(load_scenario(None, PROJECTED, "{servo: {final_focal_length_mm: 45.0}}"))


# ---- the pure parts ------------------------------------------------------

def look_with(**changes) -> Look:
    look = Look(time_s=1.0, u=np.array([1.0, 2.0, 3.0]), u_reason="",
                target_uv={"left_camera": np.array([10.0, -5.0]), "right_camera": None},
                target_reason={}, target_size_px=50.0,
                reference_uv={"left_camera": np.array([20.0, -9.0])})
    return dc.replace(look, **changes)


def test_a_finite_look_passes_and_each_non_finite_part_is_named():
    assert look_with().non_finite() == ""
    assert look_with(target_size_px=float("nan")).non_finite() == ""  # not measured
    assert "left_camera target" in look_with(
        target_uv={"left_camera": np.array([np.nan, 1.0])}).non_finite()
    assert "left_camera reference" in look_with(
        reference_uv={"left_camera": np.array([1.0, np.inf])}).non_finite()
    assert look_with(u=np.array([0.0, -np.inf, 1.0])).non_finite().startswith("u ")
    assert "size" in look_with(target_size_px=float("inf")).non_finite()


def test_only_contacts_of_the_task_bodies_are_named():
    labels = {1: "reference_disk", 2: "target_disk", 3: "target_disk: post", 4: "lab_floor",
              5: "iiwa_link_7"}
    task = frozenset({"reference_disk", "target_disk"})
    assert name_task_contact([], labels, task) == ""
    assert name_task_contact([(4, 5)], labels, task) == ""            # arm on the floor
    assert name_task_contact([(4, 5), (3, 1)], labels, task) == "reference_disk with target_disk: post"
    assert name_task_contact([(5, 2)], labels, task) == "target_disk with iiwa_link_7"
    assert name_task_contact([(9, 1)], labels, task) == "reference_disk with unnamed geometry"
    # One pair, one name, whichever way round the geometry engine reports it:
    # the disks touching is the name the executor lets the goal have.
    assert name_task_contact([(1, 2)], labels, task) == DISKS_TOUCHING
    assert name_task_contact([(2, 1)], labels, task) == DISKS_TOUCHING


# ---- in trials -----------------------------------------------------------

@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_tracker_that_outputs_non_finite_corners_fails_by_name(trial, monkeypatch, bad):
    # The projected tracker's output from the probe stage on: the left
    # camera's target corner is NaN (or inf) though flagged found, as a
    # tracker's division by zero would make it. The controller must never be
    # handed it; the trial fails after servo.lost_track_looks such looks.
    project = tracker_module.project_observation

    def corrupted(*args, **kwargs):
        observation = project(*args, **kwargs)
        if observation.time_s > 1.0 and observation.target.found:
            target = dc.replace(observation.target, corner_px=np.array([bad, 100.0]))
            return dc.replace(observation, target=target)
        return observation

    monkeypatch.setattr(tracker_module, "project_observation", corrupted)
    record = run_trial(trial, 0)
    assert not record["converged"]
    assert record["reason"].startswith(NON_FINITE)
    assert "target corner" in record["reason"]


def test_a_camera_that_delivers_no_frames_is_named(trial):
    def unplug(trial, context):
        camera = trial.rig.cameras["right_camera"]
        camera.Disconnect(camera.GetMyMutableContextFromRoot(context))

    record = run_trial(trial, 0, on_context=unplug)
    assert not record["converged"]
    assert record["reason"] == f"{NO_FRAMES} (right_camera)"
    servo = trial.scenario.servo
    assert record["sim_time_s"] < 2 * servo.look_timeout_s + servo.rest_s


def test_a_camera_that_stops_delivering_mid_servo_is_named(trial):
    def unplug_during_approach(trial, context):
        if supervisor_memory(trial, context).stage == "approach":
            camera = trial.rig.cameras["left_camera"]
            camera.Disconnect(camera.GetMyMutableContextFromRoot(context))

    record = run_trial(trial, 0, during=unplug_during_approach)
    assert not record["converged"]
    assert record["reason"] == f"{LOST_TRACK} (no new observation from left_camera)"
    assert record["failure"] == dict(code=LOST_TRACK, detail="no new observation from left_camera")


@pytest.mark.parametrize("camera", ["left_camera", "right_camera"])
def test_a_lens_that_stops_short_of_its_command_is_named(zooming_trial, camera):
    # The lens's motor jams 2 mm past the start: the first zoom stage
    # (the law's zoom_step_mm long) measures a k far from the commanded ratio.
    scenario = zooming_trial.scenario
    start = scenario.lens.initial_focal_length_mm
    k_jammed, k_commanded = (start + 2.0) / start, (start + scenario.servo.controller.zoom_step_mm) / start
    assert abs(k_jammed / k_commanded - 1) > scenario.servo.zoom_check_tolerance

    def jam(trial, context):
        lens = trial.rig.lenses[camera]
        lens.Jam(lens.GetMyMutableContextFromRoot(context), start + 2.0)

    record = run_trial(zooming_trial, 0, on_context=jam)
    assert not record["converged"]
    assert record["reason"].startswith(f"{LENS_SHORT} ({camera}: k measured")


def test_the_lens_check_passes_a_lens_that_reaches_its_command(zooming_trial):
    record = run_trial(zooming_trial, 0)
    assert record["converged"], record["reason"]


def _reference_disk_pose(trial, context) -> RigidTransform:
    plant = trial.rig.plant
    return plant.EvalBodyPoseInWorld(plant.GetMyContextFromRoot(context),
                                     plant.GetBodyByName("reference_disk"))


def _place_target(trial, context, X_W_target: RigidTransform) -> None:
    plant = trial.rig.plant
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context),
                          plant.GetBodyByName("target_disk"), X_W_target)


@pytest.mark.parametrize("where, part", [
    # The target's face 20 mm beside the reference disk's centre, in its plane.
    ([0.0, 0.02, 0.0], "target_disk"),
    # The target 0.3 m above, so that its post (8 mm radius, 12 mm behind the
    # face, models/target_disk.sdf) runs through the reference disk.
    ([-0.012, 0.0, 0.3], "target_disk: post"),
])
def test_the_disks_touching_is_detected_and_named(trial, where, part):
    placed = {}

    def overlap(trial, context):
        placed["X"] = _reference_disk_pose(trial, context) @ RigidTransform(where)
        _place_target(trial, context, placed["X"])

    record = run_trial(trial, 0, on_context=overlap)
    assert not record["converged"]
    # Detected, not felt: the plant has no collision geometry by default.
    assert _moved_m(record, placed["X"]) < 1e-9
    assert record["reason"].startswith(f"{CONTACT} (")
    named = record["reason"][len(CONTACT) + 2:-1].split(" with ")
    assert sorted(named) == sorted([part, "reference_disk"])


def test_with_collision_geometry_the_contact_is_physical():
    # The plant owns the disks' collision geometry: the overlap pushes the
    # free target body away before the supervisor's first tick ends the trial.
    physical = build_trial(load_scenario(None, PROJECTED, "{collision_geometry: true}"))
    plant = physical.rig.plant
    assert plant.GetCollisionGeometriesForBody(plant.GetBodyByName("target_disk"))
    placed = {}

    def overlap(trial, context):
        X_WR = _reference_disk_pose(trial, context)
        placed["X"] = X_WR @ RigidTransform([0.0, 0.0, -0.074])
        _place_target(trial, context, placed["X"])

    record = run_trial(physical, 0, on_context=overlap)
    assert record["reason"] == f"{CONTACT} (reference_disk with target_disk)"
    assert _moved_m(record, placed["X"]) > 1e-5


def _moved_m(record: dict, X_W_placed: RigidTransform) -> float:
    return float(np.linalg.norm(np.array(record["X_W_target"]["xyz"]) - X_W_placed.translation()))


@pytest.mark.parametrize("gap_mm, touching", [(0.2, False), (-0.2, True)])
def test_contact_begins_where_the_disks_faces_meet(trial, gap_mm, touching):
    # The target turned as the reference disk, 74 mm below its centre (the
    # 94 mm faces overlap by 20 mm; the post points away, down) and moved
    # along the faces' normal by the two half-thicknesses (3.3 mm disks)
    # plus the gap: apart or overlapping by 0.2 mm.
    context = trial.diagram.CreateDefaultContext()
    X_WR = _reference_disk_pose(trial, context)
    _place_target(trial, context, X_WR @ RigidTransform([0.0033 + gap_mm / 1000, 0.0, -0.074]))
    rig = trial.rig
    contact = rig.diagram.GetOutputPort("contact").Eval(rig.diagram.GetMyContextFromRoot(context))
    assert bool(contact) == touching, contact


def test_a_shape_s_bounding_radius_holds_its_corners():
    shift = RigidTransform([0.03, 0.0, -0.04])         # 50 mm from the origin
    assert bounding_radius_m(Box(0.02, 0.06, 0.03), shift) == pytest.approx(0.05 + 0.035)
    assert bounding_radius_m(Cylinder(0.03, 0.08), shift) == pytest.approx(0.05 + 0.05)
    assert bounding_radius_m(Sphere(0.01), RigidTransform()) == pytest.approx(0.01)
    with pytest.raises(TypeError, match="Capsule"):
        bounding_radius_m(Capsule(0.01, 0.02), shift)


def test_a_rigid_move_s_displacement_bound_is_never_exceeded_and_tight_for_a_shift():
    rng = np.random.default_rng(3)
    radius_m = 0.1
    for _ in range(50):
        X_start = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)),
                                 rng.uniform(-1, 1, 3))
        X_now = RigidTransform(RollPitchYaw(rng.uniform(-0.3, 0.3, 3)),
                               rng.uniform(-0.01, 0.01, 3)) @ X_start
        bound = displacement_bound_m(X_start, X_now, radius_m)
        p_B = rng.normal(size=(200, 3))
        p_B *= radius_m * rng.uniform(0, 1, (200, 1)) / np.linalg.norm(p_B, axis=1, keepdims=True)
        moved = np.linalg.norm((X_now.GetAsMatrix4() - X_start.GetAsMatrix4())[:3, :3] @ p_B.T
                               + (X_now.translation() - X_start.translation())[:, None], axis=0)
        assert moved.max() <= bound + 1e-12
    shifted = RigidTransform([0.003, -0.004, 0.0]) @ X_start
    assert displacement_bound_m(X_start, shifted, radius_m) == pytest.approx(0.005)
