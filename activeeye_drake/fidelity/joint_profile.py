"""A joint-space move that starts and ends at rest: every joint follows the
same time-optimal trapezoidal velocity profile, scaled to its distance, so
that all joints arrive together and none exceeds its speed or acceleration
limit (the profile an ideal arm follows at the kinematic fidelity level)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np


@dc.dataclass(frozen=True)
class JointProfile:
    """From ``q_start`` to ``q_end`` (rad) in ``duration_s``: the path
    parameter s(t) in [0, 1] accelerates at ``accel`` (1/s^2) for
    ``ramp_s``, coasts at ``peak`` (1/s), and decelerates likewise."""

    q_start: np.ndarray
    q_end: np.ndarray
    duration_s: float
    ramp_s: float
    peak: float
    accel: float

    def s(self, t: float) -> tuple[float, float]:
        """The path parameter and its rate at ``t`` s after the start."""
        if self.duration_s <= 0.0 or t >= self.duration_s:
            return 1.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0
        T, r, a = self.duration_s, self.ramp_s, self.accel
        if t < r:
            return 0.5 * a * t * t, a * t
        if t <= T - r:
            return 0.5 * a * r * r + self.peak * (t - r), self.peak
        left = T - t
        return 1.0 - 0.5 * a * left * left, a * left

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (rad) and rates (rad/s) ``t`` s after the start."""
        s, rate = self.s(t)
        d = self.q_end - self.q_start
        if s >= 1.0:
            # Exactly the command (q_start + d may differ from it in its last bit).
            return self.q_end.copy(), np.zeros_like(d)
        return self.q_start + s * d, rate * d


def synchronised_profile(q_start: np.ndarray, q_end: np.ndarray, v_max: np.ndarray,
                         a_max: np.ndarray) -> JointProfile:
    """The shortest move from ``q_start`` to ``q_end`` (rad) on which every
    joint shares one trapezoidal shape and keeps inside ``v_max`` (rad/s)
    and ``a_max`` (rad/s^2): the path parameter's limits are the tightest
    joint's, ``V = min v_i / |d_i|`` and ``A = min a_i / |d_i|``; the move
    is a trapezoid (``T = 1/V + V/A``) where it reaches V, else a triangle
    (``T = 2 / sqrt(A)``)."""
    q_start, q_end = np.asarray(q_start, float), np.asarray(q_end, float)
    v_max, a_max = np.asarray(v_max, float), np.asarray(a_max, float)
    if np.any(v_max <= 0) or np.any(a_max <= 0):
        raise ValueError(f"joint limits must be positive: v_max {v_max}, a_max {a_max}")
    d = np.abs(q_end - q_start)
    moving = d > 0
    if not np.any(moving):
        return JointProfile(q_start, q_end, 0.0, 0.0, 0.0, 0.0)
    V = float(np.min(v_max[moving] / d[moving]))
    A = float(np.min(a_max[moving] / d[moving]))
    if V * V / A <= 1.0:
        ramp, peak = V / A, V
        duration = 1.0 / V + V / A
    else:
        ramp = 1.0 / np.sqrt(A)
        peak, duration = A * ramp, 2.0 * ramp
    return JointProfile(q_start, q_end, float(duration), float(ramp), float(peak), A)
