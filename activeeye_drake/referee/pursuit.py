"""How well a trial held the reference corner against a moving target: its
ground-truth error over time and that error's statistics over the hold
(plain numbers; the method never sees any of it)."""

from __future__ import annotations

import numpy as np

# The longest lag a pursuit's is looked for within, s.
MAX_LAG_S = 5.0


def pursuit_errors(p_reference: np.ndarray, p_target: np.ndarray,
                   offset_m: np.ndarray) -> np.ndarray:
    """The reference corner's error (n x 3, m) against the point it is held
    at: the target corner plus the approach offset (``offset_m``, world)."""
    return np.asarray(p_reference, float) - np.asarray(p_target, float) - np.asarray(offset_m)


def pursuit_lag_s(times: np.ndarray, p_held: np.ndarray, p_target: np.ndarray,
                  start_s: float, end_s: float, step_s: float) -> float | None:
    """How far behind the target the held point runs over ``[start_s,
    end_s]``: the shift ``tau`` (s, a multiple of ``step_s`` within
    MAX_LAG_S) that brings ``p_held(t)`` closest to ``p_target(t - tau)``
    in the mean square (the target's path interpolated between samples).
    None where the target stood still over the window, or it is too short."""
    times = np.asarray(times, float)
    inside = (times >= start_s - 1e-9) & (times <= end_s + 1e-9)
    if inside.sum() < 3:
        return None
    moved = np.linalg.norm(p_target[inside][-1] - p_target[inside][0])
    if moved < 1e-6:
        return None
    best, best_tau = np.inf, None
    for tau in np.arange(0.0, MAX_LAG_S + 1e-9, step_s):
        earlier = times[inside] - tau
        if earlier[0] < times[0] - 1e-9:
            break
        shifted = np.column_stack([np.interp(earlier, times, p_target[:, i]) for i in range(3)])
        cost = float(np.mean(np.sum((p_held[inside] - shifted) ** 2, axis=1)))
        if cost < best - 1e-15:
            best, best_tau = cost, float(tau)
    return best_tau


def pursuit_summary(times: np.ndarray, errors_m: np.ndarray, p_held: np.ndarray,
                    p_target: np.ndarray, start_s: float, end_s: float,
                    step_s: float) -> dict:
    """``{acquire_s, held_s, rms_mm, max_mm, lag_s}`` of the error over the
    hold ``[start_s, end_s]`` (per axis, mm; ``max`` of the magnitude)."""
    times = np.asarray(times, float)
    inside = (times >= start_s - 1e-9) & (times <= end_s + 1e-9)
    e = 1000.0 * np.asarray(errors_m, float)[inside]
    if not len(e):
        return dict(acquire_s=start_s, held_s=end_s - start_s, rms_mm=None, max_mm=None,
                    lag_s=None, samples=0)
    return dict(acquire_s=float(start_s), held_s=float(end_s - start_s),
                rms_mm=np.sqrt(np.mean(e ** 2, axis=0)).tolist(),
                max_mm=np.abs(e).max(axis=0).tolist(),
                lag_s=pursuit_lag_s(times, p_held, p_target, start_s, end_s, step_s),
                samples=int(inside.sum()))
