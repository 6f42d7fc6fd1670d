"""A target that moves (scenario.target_motion) and the pursuit of it
(trial.pursuit_s): its path against the configured motion, in the plant and
in the observations; the dynamic Broyden estimator against an analytic
oracle; a pursuit held."""

import dataclasses as dc
import math

import numpy as np
import pytest

from activeeye_drake.referee.ground_truth import project_world_point
from activeeye_drake.rig.target_path import deadbeat_wrench
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.scenario.target_motion import Circle, Jump, Line, Still, circle_axes
from activeeye_drake.servo.estimators import Broyden, DynamicBroyden
from activeeye_drake.servo.protocol import LearnFromProbes, LearnFromStep
from activeeye_drake.trial import build_trial, draw_setup, run_trial

KINEMATIC = "{sensor: {fidelity: kinematic}}"
PROJECTED = "{sensor: {fidelity: projected}}"
NO_NOISE = ("{perception: {error_model: {"
            "target: {bias_px: [0, 0], sigma_px: [0, 0], size_sigma_fraction: 0}, "
            "reference: {bias_px: [0, 0], sigma_px: [0, 0], size_sigma_fraction: 0}}}}")


# ---- the paths ------------------------------------------------------------

def test_a_line_moves_at_its_velocity_from_its_start():
    line = Line(velocity_mm_s=[1.0, -2.0, 0.5], start_s=3.0)
    assert np.allclose(line.offset_m(2.0), 0.0)
    assert np.allclose(line.offset_m(7.0), 1e-3 * 4.0 * np.array([1.0, -2.0, 0.5]))
    assert np.allclose(line.velocity_m_s(5.0), [1e-3, -2e-3, 5e-4])
    assert np.allclose(line.velocity_m_s(1.0), 0.0)


@pytest.mark.parametrize("normal", [[1, 0, 0], [0, 0, 1], [1, 1, 0.5]])
def test_a_circle_keeps_its_radius_and_plane_and_period(normal):
    circle = Circle(radius_mm=20.0, period_s=8.0, normal=normal)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    for t in np.linspace(0.0, 8.0, 17):
        offset = circle.offset_m(t)
        assert np.linalg.norm(offset) == pytest.approx(0.020, abs=1e-12)
        assert abs(offset @ n) < 1e-12
        # Its velocity is the path's derivative, at speed 2 pi R / P.
        h = 1e-6
        numeric = (circle.offset_m(t + h) - circle.offset_m(t - h)) / (2 * h)
        assert np.allclose(circle.velocity_m_s(t), numeric, atol=1e-8)
        assert np.linalg.norm(circle.velocity_m_s(t)) == pytest.approx(
            2 * math.pi * 0.020 / 8.0)
    assert np.allclose(circle.offset_m(1.3), circle.offset_m(9.3))
    e1, e2 = circle_axes(normal)
    # Right-handed about the normal.
    assert np.allclose(np.cross(e1, e2), n)


def test_a_jump_steps_once():
    jump = Jump(offset_mm=[0.0, 10.0, -5.0], at_s=4.0)
    assert np.allclose(jump.offset_m(3.999), 0.0)
    assert np.allclose(jump.offset_m(4.0), [0.0, 0.010, -0.005])
    assert np.allclose(jump.offset_m(60.0), [0.0, 0.010, -0.005])
    assert not Still().moves and jump.moves


@pytest.mark.parametrize("text, names", [
    ("{target_motion: !Circle {period_s: 0}}", "period_s = 0.0"),
    ("{target_motion: !Circle {period_s: -3}}", "period_s = -3.0"),
    ("{target_motion: !Line {velocity_mm_s: [0, 2]}}", "velocity_mm_s = [0.0, 2.0]"),
    ("{target_motion: !Jump {offset_mm: [1, 2, 3, 4]}}", "offset_mm"),
    ("{target_motion: !Circle {normal: [0, 0, 0]}}", "not all zero"),
    ("{target_motion: !Line {velocity_mm_s: [0, 10, 0]}}", "trial.max_sim_time_s = 90"),
    ("{target_motion: !Line {velocity_mm_s: [.nan, 1, 0]}}", "velocity_mm_s"),
    ("{trial: {pursuit_s: 5}, servo: {controller: !Calibrated {}}}", "does not"),
    ("{trial: {pursuit_s: -1}}", "trial.pursuit_s = -1"),
    ("{target_motion: !Wobble {}}", "!Wobble"),
])
def test_bad_motion_is_one_line_naming_it(text, names):
    with pytest.raises(ScenarioError) as error:
        load_scenario("sims/default.yaml", text)
    message = str(error.value)
    assert names in message and "\n" not in message


# ---- the target in the plant and in the observations ---------------------

def _corner_path(trial, seed: int, times) -> np.ndarray:
    """Where the configured motion has the target corner at ``times``: the
    seed's drawn pose, translated by the motion (independent of the stage)."""
    setup = draw_setup(trial, seed)
    plant = trial.rig.plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("target_corner")
    p_B = frame.CalcPose(context, frame.body().body_frame()).translation()
    corner = setup.X_W_target @ p_B
    return np.array([corner + trial.scenario.target_motion.offset_m(t) for t in times])


@pytest.mark.parametrize("level", [KINEMATIC, PROJECTED])
@pytest.mark.parametrize("motion", [
    "!Line {velocity_mm_s: [0, 3, -1], start_s: 0.5}",
    "!Circle {radius_mm: 8, period_s: 4, normal: [1, 0, 0]}",
    "!Jump {offset_mm: [0, 4, 0], at_s: 1.0}"])
def test_the_plant_holds_the_target_on_its_path(level, motion):
    scenario = load_scenario("sims/default.yaml", level, f"{{target_motion: {motion}, "
                             "trial: {max_sim_time_s: 4}}")
    trial = build_trial(scenario)
    record = run_trial(trial, seed=1)
    path = np.array(record["target_path"])
    assert len(path) >= 30
    expected = _corner_path(trial, 1, path[:, 0])
    # Posed exactly on ideal motion; where the plant steps, its stage brings
    # the body onto the path at every step (to rounding).
    assert np.abs(path[:, 1:] - expected).max() < 1e-6


def _target_sightings(rig, context):
    """(camera, observation) for each camera whose observation now has the
    target."""
    for camera in ("left_camera", "right_camera"):
        observation = rig.diagram.GetOutputPort(f"{camera}.observation").Eval(
            rig.diagram.GetMyContextFromRoot(context))
        if observation.target.found and np.isfinite(observation.time_s):
            yield camera, observation


def test_the_observations_see_the_target_where_its_path_has_it():
    scenario = load_scenario(
        "sims/default.yaml", PROJECTED, NO_NOISE,
        "{servo: {active_head: false, final_focal_length_mm: 25}, "
        "target_motion: !Circle {radius_mm: 10, period_s: 6, normal: [1, 0, 0]}, "
        "trial: {max_sim_time_s: 3}}")
    trial = build_trial(scenario)
    rig = trial.rig
    checked = []

    def compare(trial, context):
        for camera, observation in _target_sightings(rig, context):
            p_W = _corner_path(trial, 2, [observation.time_s])[0]
            uv = project_world_point(rig, context, camera, p_W)
            checked.append(float(np.abs(observation.target.corner_px - uv).max()))

    run_trial(trial, seed=2, during=compare)
    assert len(checked) >= 20
    assert max(checked) < 1e-6


def test_the_rendered_images_see_the_target_move():
    # At the rendered level the disk is posed in the plant and SceneGraph, so
    # the corner the tracker finds in each rendered image follows the
    # projection of the configured path (to the tracker's sub-pixel accuracy)
    # while the path carries it many pixels from where it started.
    scenario = load_scenario(
        "sims/default.yaml",
        "{servo: {active_head: false, final_focal_length_mm: 25}, "
        "target_motion: !Line {velocity_mm_s: [0, 4, 2]}, trial: {max_sim_time_s: 3}}")
    assert scenario.sensor.fidelity == "rendered"
    trial = build_trial(scenario)
    rig = trial.rig
    off_path, travelled = [], []

    def compare(trial, context):
        for camera, observation in _target_sightings(rig, context):
            now, start = _corner_path(trial, 3, [observation.time_s, 0.0])
            found = observation.target.corner_px
            off_path.append(float(np.abs(found - project_world_point(rig, context, camera, now)).max()))
            travelled.append(float(np.linalg.norm(
                found - project_world_point(rig, context, camera, start))))

    run_trial(trial, seed=3, during=compare)
    assert len(off_path) >= 20
    assert max(off_path) < 0.5
    assert max(travelled) > 8.0


def test_the_path_is_drawn_over_the_outline_of_a_target_moving_along_its_edge():
    # Moving along its face, the target corner's path runs along the disk's
    # own top edge: drawn under the outline it would not be seen.
    from activeeye_drake.rig.corner_tracking import CameraObservation, DiskObservation
    from activeeye_drake.views.overlay import (LEGEND_ROW_PX, TARGET_COLOUR, TRAIL_COLOUR,
                                               annotated_view)
    quad = np.array([[100.0, 50.0], [200.0, 50.0], [200.0, 150.0], [100.0, 150.0]])
    target = DiskObservation(found=True, corner_px=quad[1], quad_px=quad)
    lost = DiskObservation(found=False, reason="out_of_view")
    observation = CameraObservation(0.0, np.array([160.0, 120.0]), target, lost)
    rgb = np.zeros((240, 320, 3), np.uint8)
    trail = np.array([[120.0, 50.0], [200.0, 50.0]])
    plain = annotated_view(rgb, observation)
    drawn = annotated_view(rgb, observation, trail_px=trail)

    def nearest(pixel):   # of the two colours (lines are antialiased)
        gaps = [np.linalg.norm(pixel.astype(float) - c) for c in (TARGET_COLOUR, TRAIL_COLOUR)]
        return (TARGET_COLOUR, TRAIL_COLOUR)[int(np.argmin(gaps))]
    assert nearest(plain[50, 150]) == TARGET_COLOUR
    assert nearest(drawn[50, 150]) == TRAIL_COLOUR
    assert nearest(drawn[50, 110]) == TARGET_COLOUR   # the edge beyond the path
    assert drawn.shape[0] == plain.shape[0] + LEGEND_ROW_PX
    # A still target's path is a point: nothing to name.
    still = annotated_view(rgb, observation, trail_px=np.array([[200.0, 50.0]] * 5))
    assert still.shape[0] == plain.shape[0]


def test_a_still_target_adds_nothing():
    plain = load_scenario("sims/default.yaml", KINEMATIC)
    still = load_scenario("sims/default.yaml", KINEMATIC,
                          "{target_motion: !Still {}, trial: {pursuit_s: 0}}")
    a, b = build_trial(plain), build_trial(still)
    assert b.rig.target_stage is None and b.rig.ground_truth_log is None
    ra, rb = run_trial(a, seed=3), run_trial(b, seed=3)
    for key in ("wall_time_s", "timing_s"):
        ra.pop(key), rb.pop(key)
    assert ra == rb and "pursuit" not in ra


def test_the_deadbeat_wrench_reaches_its_point_in_one_step():
    # The plant's discrete update: v+ = v + h F / m, p+ = p + h v+.
    m, h = 0.02, 0.005
    p, v = np.array([0.7, 0.1, 0.4]), np.array([0.01, -0.02, 0.0])
    target = np.array([0.7003, 0.0999, 0.4001])
    _, force = deadbeat_wrench(m, np.eye(3) * 1e-5, p, v, np.eye(3), np.zeros(3), target,
                               np.eye(3), h)
    v_next = v + h * force / m
    assert np.allclose(p + h * v_next, target, atol=1e-15)


# ---- the dynamic Broyden estimator ----------------------------------------

def test_dynamic_broyden_recovers_J_under_a_constant_target_velocity():
    """Oracle: u = J (T - F). The target moves at v_T, so a step dF over dt
    changes u by J (v_T dt - dF) and the target's own terms by J v_T dt.
    From a J 30 % off, the dynamic update converges to J and to the rate
    J v_T; Broyden's, blind to the target's part, does not."""
    rng = np.random.default_rng(0)
    J_true = np.array([[1800.0, 200.0, -100.0], [150.0, -2100.0, 80.0],
                       [-900.0, 60.0, 400.0]])
    v_T = np.array([0.0, 0.002, 0.0])          # 2 mm/s along the face
    dt = 0.4
    probes = np.eye(3) * 0.01
    du_probes = np.column_stack([J_true @ (v_T * dt - probes[:, i]) for i in range(3)])
    target_du_probes = np.column_stack([J_true @ v_T * dt] * 3)
    dynamic = DynamicBroyden(max_relative_change=10.0)
    plain = Broyden(max_relative_change=10.0)
    step = LearnFromProbes(du_probes, probes, target_du=target_du_probes,
                           dt_s=np.full(3, dt))
    d = dynamic.initialise(step.du, step.dF, step=step)
    assert np.allclose(d.J, J_true, rtol=1e-9)
    assert np.allclose(d.du_dt, J_true @ v_T)
    d = dc.replace(d, J=1.3 * J_true)
    b = plain.initialise(du_probes, probes)
    for _ in range(40):
        dF = rng.normal(size=3) * 0.004
        du = J_true @ (v_T * dt - dF)
        step = LearnFromStep(dF, du, target_du=J_true @ v_T * dt, dt_s=dt)
        d = dynamic.update(d, dF, du, step=step)
        b = plain.update(b, dF, du)
    assert np.linalg.norm(d.J - J_true) / np.linalg.norm(J_true) < 1e-6
    assert np.allclose(d.du_dt, J_true @ v_T, rtol=1e-9)
    assert np.linalg.norm(b.J - J_true) / np.linalg.norm(J_true) > 0.05


# ---- a pursuit -------------------------------------------------------------

def kinematic_record(*texts: str, seed: int = 0) -> dict:
    """A kinematic trial of the default rig with ``texts`` over it."""
    return run_trial(build_trial(load_scenario("sims/default.yaml", KINEMATIC, *texts)),
                     seed=seed)


def test_a_pursuit_holds_a_moving_target_within_the_bound():
    record = kinematic_record("{servo: {estimator: !DynamicBroyden {}}, "
                            "target_motion: !Line {velocity_mm_s: [0, 2, 0]}, "
                            "trial: {max_sim_time_s: 25, pursuit_s: 8}}")
    pursuit = record["pursuit"]
    assert record["converged"], record["reason"]
    assert pursuit["held_s"] >= 8.0
    assert all(r <= b for r, b in zip(pursuit["rms_mm"], record["one_pixel_bound_mm"]))
    # The path is the reference corner's error against the moving goal
    # (the target corner plus the approach offset), at the target's samples.
    path, target = np.array(record["pursuit_path"]), np.array(record["target_path"])
    assert np.allclose(path[:, 0], target[:, 0])
    inside = (path[:, 0] >= pursuit["acquire_s"]) & (
        path[:, 0] <= pursuit["acquire_s"] + pursuit["held_s"])
    assert np.allclose(np.sqrt(np.mean(path[inside, 1:] ** 2, axis=0)), pursuit["rms_mm"])
    assert record["stage_time_s"]["pursue"] >= 8.0


def test_ibvs_with_feed_forward_holds_what_plain_ibvs_loses():
    """A calibrated baseline for a moving target: IBVS stalls on a target
    moving at 2 mm/s (each step chases where the target was), and with the
    target's triangulated velocity fed forward it holds it."""
    records = {}
    for feed_forward in (False, True):
        records[feed_forward] = kinematic_record(
            f"{{servo: {{controller: !Ibvs {{feed_forward: {str(feed_forward).lower()}}}}}, "
            "target_motion: !Line {velocity_mm_s: [0, 2, 0]}, "
            "trial: {max_sim_time_s: 25, pursuit_s: 6}}")
    assert records[True]["method"] == "ibvs+feed_forward:as_calibrated"
    assert records[True]["converged"], records[True]["reason"]
    assert records[True]["pursuit"]["held_s"] >= 6.0
    assert not records[False]["converged"]
    assert records[False]["pursuit"] is None     # it never acquired the target


def test_the_studys_smallest_cell_runs_as_a_campaign_and_writes_its_page(tmp_path):
    """sims/moving_target.yaml cut to one cell (the predicting law, static
    head, 25 mm, 2 mm/s along the face, two seeds): every trial pursues the
    moving target and the page's analysis reads it."""
    from activeeye_drake.analysis import moving_target
    from activeeye_drake.campaigns.campaign import run_campaign
    scenario = load_scenario(
        "sims/moving_target.yaml", KINEMATIC,
        "{campaign: {methods: [!Uncalibrated {}], estimators: [!DynamicBroyden {}], "
        "heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 2, "
        "sweep: {values: [2.0]}}}")
    records = run_campaign(scenario, tmp_path / "face_kinematic", workers=1, progress=False)
    assert len(records) == 2
    for record in records:
        assert record["sweep_value"] == 2.0
        assert record["target_motion"]["velocity_mm_s"] == [0.0, 2.0, 0.0]
        assert moving_target.speed_mm_s(record) == 2.0
        assert record["converged"], record["reason"]
    moving_target.main(["--campaigns", str(tmp_path), "--out", str(tmp_path / "page.md")])
    text = (tmp_path / "page.md").read_text()
    assert "| uncalibrated (DynamicBroyden) | 2 | 2 of 2" in text
    assert (tmp_path / "page.png").stat().st_size > 10_000


def test_continuous_servoing_looks_at_its_rate_while_the_arm_moves():
    """servo.continuous: a look servo.continuous_period_s after each step's
    command, the arm still moving, so the hold's loop runs at about that
    period plus the look's latency (a frame and the tracker's delay, on
    the supervisor's ticks), faster than look and move, which settles at
    least servo.min_settle_s after every move before it looks."""
    base = ("{servo: {estimator: !DynamicBroyden {}}, "
            "target_motion: !Line {velocity_mm_s: [0, 2, 0]}, "
            "trial: {max_sim_time_s: 25, pursuit_s: 8}}")
    records = {}
    for continuous in (False, True):
        scenario = load_scenario("sims/default.yaml", KINEMATIC, base,
                                 f"{{servo: {{continuous: {str(continuous).lower()}}}}}")
        records[continuous] = run_trial(build_trial(scenario), seed=0)
    servo = scenario.servo
    latency = (scenario.sensor.frame_period_s + scenario.perception.tracker_delay_s
               + 2 * servo.tick_s)
    assert records[True]["executor"] == "continuous"
    assert records[False]["executor"] == "look_and_move"
    assert records[True]["converged"], records[True]["reason"]
    period = records[True]["pursuit"]["look_period_s"]
    assert servo.continuous_period_s <= period <= servo.continuous_period_s + latency + 0.05
    assert records[False]["pursuit"]["look_period_s"] > servo.min_settle_s
    assert period < records[False]["pursuit"]["look_period_s"]


def test_a_target_that_jumps_out_of_view_is_searched_for_and_named():
    """A 150 mm jump during the hold at 45 mm (the image spans about 280 mm
    there, 2 m away): the target leaves both views, the servo searches
    again (its record says why), acquires it again and the hold, which
    counts that time, is not held."""
    record = kinematic_record("{servo: {estimator: !DynamicBroyden {}, final_focal_length_mm: 45}, "
                            "target_motion: !Jump {offset_mm: [0, 150, 0], at_s: 9}, "
                            "trial: {max_sim_time_s: 40, pursuit_s: 8}}")
    assert any("the target left the view" in why for why in record["recoveries"])
    assert record["failure"]["code"] == "not_held"
    assert record["pursuit"]["held_s"] > 8.0
    # The search found it again: the final move was made beside it.
    assert abs(record["error_mm"][1]) < 5.0
