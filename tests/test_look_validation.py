"""Look validation on streams of looks: a clean stream has nothing rejected;
each check rejects the outlier it is for, and a change seen twice is believed."""

import numpy as np
import pytest

from activeeye_drake.rig.pseudo_image import pseudo_image_vector, relative_stereo_disparity
from activeeye_drake.servo.look_validation import (CONFIRMED, OFF_PREDICTION, STEREO_DISAGREEMENT,
                                                   TARGET_MOVED, ValidationLimits, ValidationState,
                                                   relative_vertical_disparity, validate)
from activeeye_drake.servo.protocol import Look

# The tracker's error model (perception.error_model's defaults).
SIGMA_T, SIGMA_R = np.array([0.072, 0.038]), np.array([0.062, 0.035])
LIMITS = ValidationLimits(target_sigma_px=SIGMA_T, reference_sigma_px=SIGMA_R)


def look(target, reference, time_s=0.0):
    """A look from per-camera corners (centred px), its pseudo-image by eq. (1)."""
    target = {c: np.asarray(v, float) for c, v in target.items()}
    reference = {c: np.asarray(v, float) for c, v in reference.items()}
    rsd = relative_stereo_disparity(target["left_camera"], reference["left_camera"],
                                    target["right_camera"], reference["right_camera"], 40.0)
    u = pseudo_image_vector(target["left_camera"], reference["left_camera"], rsd)
    return Look(time_s=time_s, u=u, u_reason="", target_uv=target,
                target_reason={c: "" for c in target}, target_size_px=100.0,
                reference_uv=reference, reference_reason={c: "" for c in reference})


TARGET = {"left_camera": (-40.0, -90.0), "right_camera": (-20.0, -92.0)}


def reference_at(step: int):
    """The reference corner walking towards the target, 2 px a step, both cameras."""
    return {"left_camera": (-100.0 + 2 * step, -160.0 + 2 * step),
            "right_camera": (-80.0 + 2 * step, -161.0 + 2 * step)}


def noisy(corners, rng, sigma):
    return {c: np.asarray(v) + rng.normal(0.0, sigma) for c, v in corners.items()}


def clean_look(rng, pose, target=TARGET):
    return pose, look(noisy(target, rng, SIGMA_T), noisy(reference_at(pose), rng, SIGMA_R))


def clean_stream(rng, steps=40):
    """(pose, look): one look at each pose of the walk."""
    return [clean_look(rng, i) for i in range(steps)]


def retaken(stream, i, bad_look, rng):
    """The stream with look i replaced by ``bad_look`` and a clean retake at
    the same pose after it (the executor looks again without moving)."""
    pose = stream[i][0]
    return stream[:i] + [(pose, bad_look), clean_look(rng, pose)] + stream[i + 1:]


def run(stream, with_model=False):
    """Validates each look in turn, the arm commanded 2 mm between poses;
    with a model, the true geometry's change from the last accepted pose is
    the prediction. Returns the reasons ('' for accepted) and the state."""
    state = ValidationState()
    reasons = []
    accepted = None                  # (pose, look)
    for pose, x in stream:
        if accepted is not None and pose != accepted[0]:
            state.commanded_arm(np.array([0.002 * (pose - accepted[0]), 0.0, 0.0]))
        prediction = None
        if with_model and accepted is not None and pose != accepted[0]:
            change = look(TARGET, reference_at(pose)).u - look(TARGET, reference_at(accepted[0])).u
            prediction = (accepted[1].u, change)
        reason = validate(LIMITS, state, x, prediction, 25.0)
        reasons.append(reason)
        if not reason:
            accepted = (pose, x)
    return reasons, state


def test_a_clean_stream_has_nothing_rejected():
    for seed in range(5):
        reasons, state = run(clean_stream(np.random.default_rng(seed)), with_model=True)
        assert reasons == [""] * 40 and state.rejected == {}


def test_a_displaced_target_corner_is_rejected_and_the_next_clean_look_accepted():
    rng = np.random.default_rng(1)
    stream = retaken(clean_stream(rng), 10, look({**TARGET, "right_camera": (-17.0, -96.0)},
                                                 reference_at(10)), rng)
    reasons, state = run(stream)
    assert reasons[10] == f"{TARGET_MOVED} (right_camera)"
    assert reasons[11] == "" and state.rejected == {TARGET_MOVED: 1}


def test_a_displaced_reference_corner_breaks_the_stereo_pair():
    rng = np.random.default_rng(2)
    bad = reference_at(20)
    bad["left_camera"] = (bad["left_camera"][0], bad["left_camera"][1] + 5.0)
    stream = retaken(clean_stream(rng), 20, look(TARGET, bad), rng)
    assert relative_vertical_disparity(stream[20][1]) == pytest.approx(
        relative_vertical_disparity(look(TARGET, reference_at(20))) + 5.0)
    reasons, state = run(stream)
    assert reasons[20] == STEREO_DISAGREEMENT and reasons[21] == ""


def test_a_reference_displaced_along_the_row_is_off_the_models_prediction():
    # Horizontal: the vertical disparity does not see it, the model does.
    rng = np.random.default_rng(3)
    bad = reference_at(25)
    bad["left_camera"] = (bad["left_camera"][0] + 5.0, bad["left_camera"][1])
    stream = retaken(clean_stream(rng), 25, look(TARGET, bad), rng)
    reasons, _ = run(stream, with_model=True)
    assert reasons[25] == OFF_PREDICTION and reasons[26] == ""
    reasons, _ = run(stream)          # without a model, nothing sees it
    assert reasons[25] == ""


def test_a_change_seen_twice_is_believed():
    # The head bumped: the target jumps in the right image and stays there;
    # the executor looks again at the same pose, then goes on.
    rng = np.random.default_rng(4)
    moved = {**TARGET, "right_camera": (-20.0 + 30.0, -92.0)}
    stream = clean_stream(rng, 10) + [clean_look(rng, 10 + max(0, i - 1), moved)
                                      for i in range(5)]
    reasons, state = run(stream)
    assert reasons[10] == f"{TARGET_MOVED} (right_camera)"
    assert reasons[11:] == [""] * 4
    assert state.rejected == {TARGET_MOVED: 1, CONFIRMED: 1}


def test_a_head_or_lens_command_lets_the_target_move():
    stream = clean_stream(np.random.default_rng(5), 5)
    state = ValidationState()
    for _, x in stream:
        assert validate(LIMITS, state, x, None, 25.0) == ""
    state.commanded_head()
    turned = look({c: np.asarray(v) + 40.0 for c, v in TARGET.items()}, reference_at(5))
    assert validate(LIMITS, state, turned, None, 25.0) == ""


def test_the_consensus_of_looks_outvotes_an_outlier_and_recomputes_u():
    from activeeye_drake.servo.look_validation import consensus_look
    rng = np.random.default_rng(6)
    clean = [look(noisy(TARGET, rng, SIGMA_T), noisy(reference_at(3), rng, SIGMA_R))
             for _ in range(2)]
    bad = reference_at(3)
    bad["right_camera"] = (bad["right_camera"][0] + 5.0, bad["right_camera"][1])
    truth = look(TARGET, reference_at(3))
    # The rsd moved 5 px with the outlier; the consensus's is the clean looks'.
    assert abs(look(TARGET, bad).u[2] - truth.u[2]) > 4.0
    consensus = consensus_look([clean[0], look(TARGET, bad), clean[1]], LIMITS)
    np.testing.assert_allclose(consensus.u, truth.u, atol=0.6)
    np.testing.assert_allclose(consensus.reference_uv["right_camera"],
                               reference_at(3)["right_camera"], atol=0.3)
    # Two looks that disagree on a corner give no consensus yet.
    assert consensus_look([clean[0], look(TARGET, bad)], LIMITS) is None


class _Stays:
    """A controller that only looks (and never minds what it sees)."""

    def initial_state(self):
        return type("S", (), {"stage": "refine"})()

    def act(self, state, look, situation):
        from activeeye_drake.servo.protocol import LookAgain
        return LookAgain("refine")

    def prediction(self, state):
        return None


def test_looks_rejected_in_a_row_end_the_trial_as_lost_track():
    """Every look's target somewhere else (none agrees with another): after
    servo.rejected_looks_limit refusals in a row the trial fails by name."""
    import dataclasses as dc
    from activeeye_drake.scenario import ServoConfig
    from activeeye_drake.servo import LookAndMoveExecutor, new_memory
    config = dc.replace(ServoConfig(), rejected_looks_limit=5)
    executor = LookAndMoveExecutor(config, 20.0, _Stays(), LIMITS)
    memory = new_memory(_Stays(), np.zeros(3), {}, 25.0)
    rng = np.random.default_rng(8)
    t = 0.0
    for i in range(200):
        t += 0.02
        x = None
        if memory.pending == "look":
            jump = rng.uniform(-20, 20, 2) if i > 2 else np.zeros(2)
            x = dc.replace(look({c: np.asarray(v) + jump for c, v in TARGET.items()},
                                reference_at(0)), time_s=t)
        executor.tick(memory, t, x, np.zeros(7), np.zeros(7), (-np.ones(7), np.ones(7)),
                      memory.p_WE_command)
        if memory.finished:
            break
    assert memory.reason.startswith("lost_track (5 looks in a row rejected, the last: "
                                    "target_moved")
    assert memory.validation.rejected["target_moved"] == 5


def test_a_target_moving_as_expected_is_not_an_outlier():
    """A target drifting 10 px/s in the left image and 8 px/s in the right,
    a look every 0.3 s (3 px a look, 30 of its sigmas): with no expectation
    each look after the first is refused as target_moved; told how the
    target moves, none is."""
    rate = {"left_camera": np.array([10.0, 0.0]), "right_camera": np.array([8.0, 0.0])}
    rng = np.random.default_rng(4)

    def stream(expect):
        state, refused = ValidationState(), []
        for i in range(8):
            t = 0.3 * i
            moved = {c: np.asarray(v) + rate[c] * t for c, v in TARGET.items()}
            seen = look(noisy(moved, rng, SIGMA_T), noisy(reference_at(0), rng, SIGMA_R), t)
            refused.append(validate(LIMITS, state, seen, None, 25.0,
                                    rate if expect else None))
            state.suspects = []      # each judged against the last accepted look alone
        return refused

    assert all(r == "" for r in stream(expect=True))
    assert all(r.startswith(TARGET_MOVED) for r in stream(expect=False)[1:])
