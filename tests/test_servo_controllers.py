"""The controllers and the Jacobian estimators on simulated plants, in seconds.

Each estimator learns a linear plant ``du = J_true s`` (plus noise) and must
track a J_true that changes mid-run; each controller, under the look-and-move
executor, must bring the reference corner onto the target of a two-camera
pinhole head (with a head turn behind its back for the uncalibrated ones).
"""

import dataclasses as dc

import numpy as np
import pytest
from servo_plants import PinholeHead, rotation_z, run_servo

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo.estimators import Broyden, Kalman, ReprobeOnly, Rls, Robust
from activeeye_drake.servo import (DONE, JOINT_LIMIT, LOST_TRACK, OUT_OF_REACH, Calibrated,
                                   CalibratedController, LookAndMoveExecutor,
                                   UncalibratedController, make_estimator, new_memory)
from activeeye_drake.servo.protocol import Look, LookAgain, MoveArm
from activeeye_drake.servo.uncalibrated import Uncalibrated, UncalibratedState

# A J of the rig's kind at 25 mm: image rows ~1250 px/m, the rsd row weaker.
J_TRUE = np.array([[30.0, -1250.0, 10.0], [15.0, 20.0, -1250.0], [-420.0, -60.0, 5.0]])
ESTIMATORS = {"broyden": Broyden(), "rls": Rls(), "kalman": Kalman(),
              "reprobe_only": ReprobeOnly(), "robust": Robust()}
TARGET = np.array([0.75, 0.0, 0.42])


def relative_error(J, J_true) -> float:
    return float(np.linalg.norm(J - J_true) / np.linalg.norm(J_true))


def head_turn(J: np.ndarray, degrees: float) -> np.ndarray:
    """J seen after the head turns about the vertical: the moves' frame rotates."""
    return J @ rotation_z(np.radians(degrees))


def probes(J, rng, noise_px):
    dF = 0.01 * np.eye(3)
    du = -J @ dF + noise_px * rng.normal(size=(3, 3))
    return du, dF


@pytest.mark.parametrize("name", ["broyden", "rls", "kalman", "robust"])
def test_each_estimator_tracks_a_jacobian_that_changes(name):
    """Servo-sized steps (3-10 mm, every direction), 0.05 px noise; at step 20
    the head turns 10 degrees. Each estimator starts from the probes within
    2 %, and is back within 5 % of the new J within 12 steps."""
    estimator = make_estimator(ESTIMATORS[name])
    rng = np.random.default_rng(1)
    estimate = estimator.initialise(*probes(J_TRUE, rng, 0.05))
    assert relative_error(estimate.J, J_TRUE) < 0.02
    J_new = head_turn(J_TRUE, 10.0)
    assert relative_error(J_TRUE, J_new) > 0.1  # the change is worth tracking
    errors = []
    for step in range(40):
        J = J_TRUE if step < 20 else J_new
        dF = rng.normal(size=3)
        dF *= rng.uniform(0.003, 0.010) / np.linalg.norm(dF)
        du = -J @ dF + 0.05 * rng.normal(size=3)
        estimate = estimator.update(estimate, dF, du)
        errors.append(relative_error(estimate.J, J))
    assert max(errors[:20]) < 0.05
    settled = next(i for i in range(20, 40) if all(e < 0.05 for e in errors[i:]))
    assert settled - 20 <= 12, errors[20:]


def test_reprobe_only_keeps_its_probes_and_rescales_for_zoom():
    estimator = make_estimator(ReprobeOnly())
    rng = np.random.default_rng(2)
    estimate = estimator.initialise(*probes(J_TRUE, rng, 0.05))
    same = estimator.update(estimate, np.array([0.01, 0, 0]), np.array([5.0, 5.0, 5.0]))
    assert same.J is estimate.J
    zoomed = estimator.rescale(estimate, 1.8)
    np.testing.assert_allclose(zoomed.J, 1.8 * estimate.J)
    # Learned afresh after the head turned, it has the new J.
    again = estimator.initialise(*probes(head_turn(J_TRUE, 10.0), rng, 0.05))
    assert relative_error(again.J, head_turn(J_TRUE, 10.0)) < 0.02


@pytest.mark.parametrize("name", ["rls", "kalman", "robust"])
def test_zoom_rescales_the_estimate_and_its_uncertainty_consistently(name):
    """After a zoom by k the estimator learns k J as fast as it learned J."""
    estimator = make_estimator(ESTIMATORS[name])
    rng = np.random.default_rng(3)
    estimate = estimator.rescale(estimator.initialise(*probes(J_TRUE, rng, 0.05)), 1.8)
    for _ in range(10):
        dF = rng.normal(size=3) * 0.005
        estimate = estimator.update(estimate, dF, -1.8 * J_TRUE @ dF + 0.09 * rng.normal(size=3))
    assert relative_error(estimate.J, 1.8 * J_TRUE) < 0.02


def servo_config(**changes) -> ServoConfig:
    return dc.replace(ServoConfig(), **changes)


def final_error_mm(head, memory) -> np.ndarray:
    return 1000.0 * (memory.p_WE_command - head.T)


def convergence_bound_mm(head, memory, config) -> np.ndarray:
    """Per axis, the largest error a servo that stops below
    ``config.converged_px`` (plus 3 sigma of the plant's noise on each of the
    pseudo-image's two-point differences) can leave, through J_true^-1."""
    J = head.true_jacobian(memory.p_WE_command)
    e = config.converged_px + 3.0 * np.sqrt(2.0) * head.noise_px
    return 1000.0 * np.abs(np.linalg.inv(J)).sum(axis=1) * e


START = TARGET + np.array([0.03, 0.06, 0.05])


@pytest.mark.parametrize("name", list(ESTIMATORS))
@pytest.mark.parametrize("final_mm", [25.0, 45.0])
def test_the_uncalibrated_controller_converges_with_each_estimator(name, final_mm):
    config = servo_config(estimator=ESTIMATORS[name], final_focal_length_mm=final_mm)
    head = PinholeHead(TARGET, noise_px=0.05, seed=4)
    controller = UncalibratedController(config, make_estimator(config.estimator), 25.0)
    memory = run_servo(controller, head, config, START)
    assert memory.stage == DONE, memory.reason
    error = final_error_mm(head, memory)
    assert np.all(np.abs(error) < convergence_bound_mm(head, memory, config)), error
    assert memory.focal_command_mm == final_mm
    assert relative_error(memory.controller.estimate.J, head.true_jacobian(memory.p_WE_command)) \
        < 0.1


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_the_uncalibrated_controller_survives_a_head_turn_behind_its_back(name):
    """Mid-approach the right camera turns 1 degree of pan unknown to the
    servo; every estimator must still bring the corners together."""
    config = servo_config(estimator=ESTIMATORS[name], final_focal_length_mm=35.0)
    head = PinholeHead(TARGET, noise_px=0.05, seed=5)
    controller = UncalibratedController(config, make_estimator(config.estimator), 25.0)
    turned = []

    def turn(memory, head):
        if not turned and memory.stage == "approach" and memory.controller.iterations >= 2:
            head.hidden_turn["right_camera"] = np.radians([1.0, 0.0])
            turned.append(True)

    memory = run_servo(controller, head, config, START, during=turn)
    assert turned
    assert memory.stage == DONE, memory.reason
    error = final_error_mm(head, memory)
    assert np.all(np.abs(error) < convergence_bound_mm(head, memory, config)), error


def test_the_fixating_head_turns_and_the_servo_still_converges():
    config = servo_config(fixate=True, final_focal_length_mm=45.0)
    head = PinholeHead(TARGET, noise_px=0.05, seed=6)
    controller = UncalibratedController(config, make_estimator(config.estimator), 25.0)
    memory = run_servo(controller, head, config, START)
    assert memory.stage == DONE, memory.reason
    assert memory.controller.fixated
    assert any(np.abs(v).max() > 1e-3 for v in memory.pan_tilt_command.values())
    error = final_error_mm(head, memory)
    assert np.all(np.abs(error) < convergence_bound_mm(head, memory, config)), error


def test_the_calibrated_baseline_converges_as_calibrated():
    config = servo_config(controller=Calibrated("as_calibrated"), final_focal_length_mm=45.0)
    head = PinholeHead(TARGET, noise_px=0.05, seed=7)
    memory = run_servo(CalibratedController(config, "as_calibrated", 25.0), head, config, START)
    assert memory.stage == DONE, memory.reason
    # Triangulation error of 0.05 px noise at 2 m through a 45 mm lens:
    # well inside the converged_m threshold (0.3 mm) it stops at.
    assert np.linalg.norm(final_error_mm(head, memory)) < 0.5


def test_the_calibrated_baseline_breaks_after_zoom_where_the_paper_says():
    """Calibrated at 25 mm and zoomed to 45 mm, the baseline triangulates with
    the wrong projection matrices: it ends further from the target than when
    calibrated where it ends (the paper's argument), by more than a pixel's worth."""
    errors = {}
    for condition in ("as_calibrated", "after_zoom"):
        config = servo_config(controller=Calibrated(condition), final_focal_length_mm=45.0)
        head = PinholeHead(TARGET, noise_px=0.05, seed=7)
        memory = run_servo(CalibratedController(config, condition, 25.0), head, config, START)
        errors[condition] = np.linalg.norm(final_error_mm(head, memory))
    assert errors["after_zoom"] > errors["as_calibrated"] + 0.1, errors


class _OneMove:
    """A controller that asks for one move and then for looks."""

    def initial_state(self):
        return type("S", (), {"stage": "test"})()

    def act(self, state, look, situation):
        if not getattr(state, "moved", False):
            state.moved = True
            return MoveArm("test", np.array([0.05, 0.0, 0.0]))
        return LookAgain("test", unusable="nothing")


def _tick_until_done(executor, memory, q, reached: bool):
    look = Look(time_s=0.0, u=None, u_reason="", target_uv={}, target_reason={},
                target_size_px=float("nan"))
    lower, upper = -np.ones(7), np.ones(7)
    t = 0.0
    for _ in range(500):
        t += 0.02
        command = memory.p_WE_command
        measured = command if reached else np.zeros(3)
        executor.tick(memory, t, dc.replace(look, time_s=t) if memory.pending == "look" else None,
                      q, np.zeros(7), (lower, upper), measured)
        if memory.finished:
            return memory


@pytest.mark.parametrize("q_6, reason", [(0.2, OUT_OF_REACH), (0.999, JOINT_LIMIT)])
def test_a_move_that_stops_short_names_why(q_6, reason):
    """Stopped short of its command, the arm is out of reach, or held at a
    joint limit when a joint sits at differential IK's bound."""
    config = servo_config()
    executor = LookAndMoveExecutor(config, 20.0, _OneMove())
    memory = new_memory(_OneMove(), np.zeros(3), {}, 25.0)
    q = np.zeros(7)
    q[6] = q_6
    memory = _tick_until_done(executor, memory, q, reached=False)
    assert memory.reason == reason


def test_unusable_looks_in_a_row_are_lost_track():
    config = servo_config(lost_track_looks=3)
    executor = LookAndMoveExecutor(config, 20.0, _OneMove())
    memory = new_memory(_OneMove(), np.zeros(3), {}, 25.0)
    memory = _tick_until_done(executor, memory, np.zeros(7), reached=True)
    assert memory.reason == f"{LOST_TRACK} (nothing)"
    assert memory.looks == 1 + 3


def test_the_zoom_wait_covers_a_lens_that_travels_further():
    """A right lens 20 % long travels 20 % further at the same rate: with the
    margin set to cover it, the look after a zoom comes after both lenses stop."""
    config = servo_config(zoom_travel_margin=0.2)
    executor = LookAndMoveExecutor(config, 20.0, _OneMove())
    travel_long_lens = 1.2 * (45.0 - 25.0) / 20.0
    assert executor.zoom_time_s(25.0, 45.0) >= travel_long_lens


def test_the_probes_step_up_first_then_towards_the_head_then_sideways():
    # Near the target the reference corner sits just above the target's: a
    # first step up takes the corners apart before the step towards the
    # head, where the nearer disk would slide across the other in one view.
    config = servo_config()
    head = PinholeHead(TARGET, noise_px=0.05, seed=4)
    controller = UncalibratedController(config, make_estimator(config.estimator), 25.0)
    moves, last = [], {"F": START.copy()}

    def watch(memory, head):
        step = memory.p_WE_command - last["F"]
        if np.any(step) and memory.stage == "probe":
            moves.append(step)
        last["F"] = memory.p_WE_command.copy()

    memory = run_servo(controller, head, config, START, during=watch)
    assert memory.stage == DONE, memory.reason
    probe = Uncalibrated().probe_step_m
    expected = [[0, 0, probe], [probe, 0, 0], [0, probe, 0]]
    assert len(moves) >= 6                      # the far probe and the local one
    np.testing.assert_allclose(moves[:3], expected, atol=1e-12)
    np.testing.assert_allclose(moves[-3:], expected, atol=1e-12)


def test_a_wide_way_in_keeps_the_final_stages_offset_in_pixels_and_trigger_in_metres():
    config = servo_config(final_focal_length_mm=45.0)
    controller = UncalibratedController(config, make_estimator(config.estimator), 25.0, 12.5)
    paper = UncalibratedState(zoom_plan_mm=[])
    wide = UncalibratedState(zoom_plan_mm=[], wide=True, focal_mm=12.5)
    final = UncalibratedState(zoom_plan_mm=[], wide=True, focal_mm=45.0)
    offset = config.approach_offset_m
    # Pixels scale with the focal length: 12.5 mm needs 45 / 12.5 times the
    # metres for the same pixels, and 12.5 / 45 of the pixels for the same metres.
    np.testing.assert_allclose(controller._approach_offset(wide), [0, 0, offset * 45 / 12.5])
    assert controller._zoom_trigger_px(wide) == pytest.approx(controller.law.zoom_trigger_px * 12.5 / 45)
    for s in (paper, final):
        np.testing.assert_allclose(controller._approach_offset(s), [0, 0, offset])
        assert controller._zoom_trigger_px(s) == controller.law.zoom_trigger_px


def _gaze_until_there(gaze, head: PinholeHead, corrupt_probe_px: float, looks: int = 30):
    """Runs a search gaze on the pinhole head; the pan probe's look of the
    left camera is displaced by ``corrupt_probe_px`` up and to the left (an
    outlier). Returns the gaze's state and how many looks it took (None:
    not there)."""
    from activeeye_drake.servo.gaze import GazeState
    state, F = GazeState(), head.T + np.array([0.0, 0.08, 0.08])
    for n in range(1, looks + 1):
        look = head.look(0.0, F)
        if n == 2:
            uv = dict(look.target_uv)
            uv["left_camera"] = uv["left_camera"] + corrupt_probe_px * np.array(
                [-1.0, 1.0]) / np.sqrt(2.0)
            look = dc.replace(look, target_uv=uv)
        action = gaze.act(state, look, "search")
        if action is None:
            return state, n
        for camera, turn in action.turn_rad.items():
            head.pan_tilt[camera] = head.pan_tilt[camera] + turn
    return state, None


def test_a_gaze_whose_probe_was_an_outlier_learns_its_jacobian_again():
    """A 6 px outlier on the pan probe's look (a 12.5 px change) leaves a
    Jacobian under which the left camera's gaze oscillates; learning it again
    when the gaze makes no progress brings the target to its goal."""
    from activeeye_drake.servo.gaze import GazeController
    config = servo_config()
    stuck = GazeController(config)
    stuck.MAX_REPROBES = 0
    _, never = _gaze_until_there(stuck, PinholeHead([0.7, 0.0, 0.35], noise_px=0.05), 6.0)
    assert never is None, "the outlier does not break the gaze: the test shows nothing"
    state, n = _gaze_until_there(GazeController(config),
                                 PinholeHead([0.7, 0.0, 0.35], noise_px=0.05), 6.0)
    assert n is not None and state.reprobes >= 1
    clean, n_clean = _gaze_until_there(GazeController(config),
                                       PinholeHead([0.7, 0.0, 0.35], noise_px=0.05), 0.0)
    assert n_clean is not None and clean.reprobes == 0
