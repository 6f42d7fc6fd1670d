"""The uncalibrated servo's mathematics as plain functions (sections 2.2 and 3).

The image-to-robot model is ``u = J w`` with ``u`` the pseudo-image (px) and
``w = T - F`` the target corner minus the reference corner in robot (world)
coordinates (m). Moving the reference corner by ``dF`` changes ``u`` by
``-J dF``.
"""

from __future__ import annotations

import numpy as np


def jacobian_from_probes(du: np.ndarray, dF: np.ndarray) -> np.ndarray:
    """J from probing moves: column i of ``dF`` (3 x n, m) moved the reference
    corner and changed the pseudo-image by column i of ``du`` (3 x n, px).
    Least squares for n > 3."""
    du, dF = np.atleast_2d(du), np.atleast_2d(dF)
    return -du @ np.linalg.pinv(dF)


def broyden_update(J: np.ndarray, dF: np.ndarray, du: np.ndarray, min_step_m: float,
                   max_relative_change: float) -> tuple[np.ndarray, bool]:
    """Broyden's rank-one refinement of J from one servo step, guarded.

    The step is refused (J returned unchanged, False) when it is shorter than
    ``min_step_m`` (its image change would be mostly tracking noise) or when
    the correction would change J by more than ``max_relative_change`` of its
    norm (an outlier, or a model that no longer holds: re-probe instead)."""
    s = -np.asarray(dF, float)
    norm2 = float(s @ s)
    if norm2 < min_step_m ** 2:
        return J, False
    correction = np.outer(np.asarray(du, float) - J @ s, s) / norm2
    if np.linalg.norm(correction) > max_relative_change * np.linalg.norm(J):
        return J, False
    return J + correction, True


def servo_displacement(J: np.ndarray, u: np.ndarray, u_goal: np.ndarray, gain: float,
                       max_step_m: float) -> np.ndarray:
    """The reference corner's next move (m): a fraction ``gain`` of the move
    ``J^-1 (u - u_goal)`` that would reach the goal, at most ``max_step_m``."""
    dF = gain * np.linalg.solve(J, np.asarray(u, float) - np.asarray(u_goal, float))
    length = float(np.linalg.norm(dF))
    return dF * (max_step_m / length) if length > max_step_m else dF


def offset_goal(J: np.ndarray, offset_m: np.ndarray) -> np.ndarray:
    """The pseudo-image when the reference corner sits at ``T + offset``."""
    return -J @ np.asarray(offset_m, float)


def rescale_for_zoom(J: np.ndarray, k: float) -> np.ndarray:
    """Eq. (5): after a zoom by k = f'/f every row of the model scales by k
    (the rsd depends on the reference camera's focal length only)."""
    return k * J


def zoom_factor(size_before_px: float, size_after_px: float) -> float:
    """k measured from the images: the ratio of the target's apparent sizes."""
    if not (size_before_px > 0 and size_after_px > 0):
        raise ValueError(f"apparent sizes {size_before_px}, {size_after_px} must be positive")
    return size_after_px / size_before_px


def condition_number(J: np.ndarray) -> float:
    return float(np.linalg.cond(J))


def gaze_jacobian(duv: np.ndarray, dangles: np.ndarray) -> np.ndarray:
    """The 2x2 image Jacobian of one camera's pan-tilt unit from two probing
    turns: column i of ``dangles`` (rad) moved the tracked point by column i
    of ``duv`` (px)."""
    return np.asarray(duv, float) @ np.linalg.inv(np.asarray(dangles, float))


def gaze_step(G: np.ndarray, uv: np.ndarray, uv_goal: np.ndarray, gain: float,
              max_step_rad: float) -> np.ndarray:
    """Pan-tilt change (rad) that moves the tracked point towards ``uv_goal``."""
    step = gain * np.linalg.solve(G, np.asarray(uv_goal, float) - np.asarray(uv, float))
    largest = float(np.abs(step).max())
    return step * (max_step_rad / largest) if largest > max_step_rad else step


def fit_projection_matrix(p_W: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """A camera's 3x4 projection matrix from >= 6 non-coplanar world points
    and their images (direct linear transform, Hartley-normalised): what a
    calibrated controller fits once and then trusts."""
    p_W, uv = np.asarray(p_W, float), np.asarray(uv, float)
    if len(p_W) < 6:
        raise ValueError(f"{len(p_W)} points: a projection matrix needs at least 6")
    def normaliser(x):
        centre = x.mean(axis=0)
        scale = np.sqrt(x.shape[1]) / np.mean(np.linalg.norm(x - centre, axis=1))
        T = np.eye(x.shape[1] + 1)
        T[:-1, :-1] *= scale
        T[:-1, -1] = -scale * centre
        return T
    T3, T2 = normaliser(p_W), normaliser(uv)
    X = (T3 @ np.column_stack([p_W, np.ones(len(p_W))]).T).T
    x = (T2 @ np.column_stack([uv, np.ones(len(uv))]).T).T
    rows = []
    for Xi, (u, v, w) in zip(X, x):
        rows.append(np.concatenate([np.zeros(4), -w * Xi, v * Xi]))
        rows.append(np.concatenate([w * Xi, np.zeros(4), -u * Xi]))
    _, _, vt = np.linalg.svd(np.array(rows))
    P = np.linalg.inv(T2) @ vt[-1].reshape(3, 4) @ T3
    return P / np.linalg.norm(P[2, :3])


def triangulate(P_left: np.ndarray, P_right: np.ndarray, uv_left, uv_right) -> np.ndarray:
    """A world point from its images in two calibrated cameras (OpenCV)."""
    import cv2
    X = cv2.triangulatePoints(P_left, P_right, np.asarray(uv_left, float).reshape(2, 1),
                              np.asarray(uv_right, float).reshape(2, 1))
    return (X[:3] / X[3]).ravel()
