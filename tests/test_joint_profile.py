"""The kinematic arm's move: exact at its end, as long as its limits say."""

import numpy as np
import pytest

from activeeye_drake.fidelity.joint_profile import synchronised_profile

V = np.array([1.0, 1.0, 2.0])
A = np.array([4.0, 4.0, 8.0])


def test_a_long_move_is_a_trapezoid_of_the_analytic_duration_and_ends_exactly():
    q0, q1 = np.zeros(3), np.array([2.0, -1.0, 0.5])
    profile = synchronised_profile(q0, q1, V, A)
    # Joint 0 binds: 2 rad at 1 rad/s with 4 rad/s^2 ramps: d/v + v/a.
    assert profile.duration_s == pytest.approx(2.0 / 1.0 + 1.0 / 4.0)
    q, v = profile.at(profile.duration_s)
    assert np.array_equal(q, q1) and np.array_equal(v, np.zeros(3))
    q, v = profile.at(10.0)
    assert np.array_equal(q, q1)


def test_a_short_move_is_a_triangle():
    q0, q1 = np.zeros(3), np.array([0.1, 0.0, 0.0])
    profile = synchronised_profile(q0, q1, V, A)
    # 0.1 rad never reaches 1 rad/s at 4 rad/s^2: 2 sqrt(d / a).
    assert profile.duration_s == pytest.approx(2.0 * np.sqrt(0.1 / 4.0))
    q, _ = profile.at(0.5 * profile.duration_s)
    assert q[0] == pytest.approx(0.05)


def test_every_joint_stays_inside_its_limits_and_all_arrive_together():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q0, q1 = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        profile = synchronised_profile(q0, q1, V, A)
        t = np.linspace(0.0, profile.duration_s, 2001)
        qs, vs = zip(*(profile.at(ti) for ti in t))
        qs, vs = np.array(qs), np.array(vs)
        assert np.all(np.abs(vs) <= V * (1 + 1e-9))
        accel = np.diff(vs, axis=0) / np.diff(t)[:, None]
        assert np.all(np.abs(accel) <= A * (1 + 1e-3) + 1e-9)
        # One shape for all: each joint is the same fraction of its way.
        d = q1 - q0
        fraction = (qs - q0) / np.where(d == 0, 1.0, d)
        assert np.allclose(fraction, fraction[:, [0]], atol=1e-12)
        assert np.allclose(qs[-1], q1, atol=0, rtol=0)


def test_no_move_takes_no_time_and_bad_limits_are_refused():
    assert synchronised_profile(np.ones(3), np.ones(3), V, A).duration_s == 0.0
    with pytest.raises(ValueError, match="positive"):
        synchronised_profile(np.zeros(3), np.ones(3), np.zeros(3), A)
