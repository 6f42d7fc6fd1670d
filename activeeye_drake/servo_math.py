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
                   max_relative_change: float,
                   target_du: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """Broyden's rank-one refinement of J from one servo step, guarded.

    The step is refused (J returned unchanged, False) when it is shorter than
    ``min_step_m`` (its image change would be mostly tracking noise) or when
    the correction would change J by more than ``max_relative_change`` of its
    norm (an outlier, or a model that no longer holds: re-probe instead).
    With ``target_du``, the part of ``du`` a moving target's own motion made
    over the step (the error's time change), the update is Piepmeier,
    McMurray and Lipkin's (2004) for a moving target:
    ``J + (du - target_du - J s) s^T / s^T s``, ``s = -dF``."""
    s = -np.asarray(dF, float)
    norm2 = float(s @ s)
    if norm2 < min_step_m ** 2:
        return J, False
    du = np.asarray(du, float)
    if target_du is not None:
        du = du - np.asarray(target_du, float)
    residual = du - J @ s
    correction = np.outer(residual, s) / norm2
    if np.linalg.norm(correction) > max_relative_change * np.linalg.norm(J):
        return J, False
    return J + correction, True


def target_pseudo_image(left_target, right_target,
                        min_abs_v_px: float = 40.0) -> np.ndarray | None:
    """The target corner's own terms of the pseudo-image (eq. 1):
    ``[u_lt, v_lt, u_lt - (v_lt / v_rt) u_rt]``, px, centred coordinates; the
    pseudo-image is these less the reference corner's, so a change of the
    target's image alone changes ``u`` by the change of these. None where the
    target is missing in a camera or ``|v_rt|`` is below ``min_abs_v_px``
    (the ratio is ill-conditioned there)."""
    if left_target is None or right_target is None:
        return None
    (u_l, v_l), (u_r, v_r) = left_target, right_target
    if not abs(v_r) >= min_abs_v_px:
        return None
    return np.array([u_l, v_l, u_l - v_l / v_r * u_r], float)


def smoothed_image_rates(rates: dict, before: dict, now: dict, dt_s: float,
                         weight: float) -> dict:
    """Each camera's image rate of a point, px/s, from its positions
    ``before`` and ``now`` (camera -> (2,) or None) ``dt_s`` apart, smoothed
    exponentially into ``rates`` (``weight``: the newest measurement's).
    Returns the new rates (a camera missing at either look keeps its old one)."""
    out = dict(rates)
    if not dt_s > 0:
        return out
    for camera, p in now.items():
        q = before.get(camera)
        if p is None or q is None:
            continue
        rate = (np.asarray(p, float) - np.asarray(q, float)) / dt_s
        old = out.get(camera)
        out[camera] = rate if old is None else (1 - weight) * old + weight * rate
    return out


def probe_information(dF: np.ndarray) -> np.ndarray:
    """The 3 x 3 information ``S S^T`` of probing moves ``dF`` (3 x n, m):
    what least squares over those moves knows about each row of J."""
    S = np.atleast_2d(np.asarray(dF, float))
    return S @ S.T


def rls_update(J: np.ndarray, P: np.ndarray, dF: np.ndarray, du: np.ndarray,
               forgetting: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of recursive least squares with exponential forgetting for
    ``du = J s``, ``s = -dF`` (the reference corner moved by ``dF``; every row of
    J has the same regressor ``s``). ``P`` (3 x 3) is the regressors' inverse
    information; ``forgetting`` in (0, 1] discounts each older step."""
    s = -np.asarray(dF, float)
    Ps = P @ s
    gain = Ps / (forgetting + float(s @ Ps))
    J_new = J + np.outer(np.asarray(du, float) - J @ s, gain)
    P_new = (P - np.outer(gain, Ps)) / forgetting
    return J_new, 0.5 * (P_new + P_new.T)


def kalman_update(J: np.ndarray, P: np.ndarray, dF: np.ndarray, du: np.ndarray,
                  process_variance: float, measurement_variance: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """One predict-and-correct step of a Kalman filter on ``x = vec(J)``
    (column-major, 9 states) with a random-walk model ``x' = x + w``,
    ``w ~ N(0, process_variance I)``, measured through ``du = (s^T (x) I3) x + n``,
    ``n ~ N(0, measurement_variance I3)``, ``s = -dF``. ``P`` is 9 x 9."""
    s = -np.asarray(dF, float)
    x = np.asarray(J, float).reshape(-1, order="F")
    P = P + process_variance * np.eye(9)
    H = np.kron(s.reshape(1, 3), np.eye(3))
    innovation = np.asarray(du, float) - H @ x
    S = H @ P @ H.T + measurement_variance * np.eye(3)
    K = np.linalg.solve(S, H @ P).T
    x = x + K @ innovation
    P = (np.eye(9) - K @ H) @ P
    return x.reshape(3, 3, order="F"), 0.5 * (P + P.T)


def kalman_initial_covariance(dF: np.ndarray, measurement_variance: float) -> np.ndarray:
    """vec(J)'s covariance after least squares over probing moves ``dF``
    (3 x n), each image change measured with ``measurement_variance`` per
    component: ``measurement_variance * inv(S S^T) (x) I3``."""
    return measurement_variance * np.kron(np.linalg.inv(probe_information(dF)), np.eye(3))


def capped_step(step_m: np.ndarray, max_step_m: float) -> np.ndarray:
    """A move (m) shortened along its own direction to at most ``max_step_m``
    (every law's steps are capped alike)."""
    length = float(np.linalg.norm(step_m))
    return step_m * (max_step_m / length) if length > max_step_m else step_m


def servo_displacement(J: np.ndarray, u: np.ndarray, u_goal: np.ndarray, gain: float,
                       max_step_m: float) -> np.ndarray:
    """The reference corner's next move (m): a fraction ``gain`` of the move
    ``J^-1 (u - u_goal)`` that would reach the goal, at most ``max_step_m``."""
    dF = gain * np.linalg.solve(J, np.asarray(u, float) - np.asarray(u_goal, float))
    return capped_step(dF, max_step_m)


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


def huber_jacobian(dF: np.ndarray, du: np.ndarray, threshold_px: float,
                   J_prior: np.ndarray | None = None, prior_weight: float = 0.01,
                   iterations: int = 10) -> np.ndarray:
    """J of ``du = J s``, ``s = -dF``, from the steps in the columns of ``dF``
    (3 x n, m) and ``du`` (3 x n, px), by iteratively reweighted least
    squares with Huber's weights: a step whose image change is off the fit by
    ``r`` px more than ``threshold_px`` counts ``threshold_px / r`` as much
    (each row of J on its own residuals), so one corrupted step cannot pull J
    more than its weight. ``J_prior``, weighted by ``prior_weight`` of the
    steps' mean information, holds J where the steps do not reach (a window
    of steps along one direction)."""
    S = -np.atleast_2d(np.asarray(dF, float))
    U = np.atleast_2d(np.asarray(du, float))
    n = S.shape[1]
    ridge = prior_weight * float(np.trace(S @ S.T)) / 3.0 if J_prior is not None else 0.0
    prior = np.zeros((3, 3)) if J_prior is None else np.asarray(J_prior, float)
    w = np.ones((3, n))
    J = prior
    for _ in range(iterations):
        rows = []
        for i in range(3):
            SW = S * w[i]
            rows.append(np.linalg.solve(SW @ S.T + ridge * np.eye(3),
                                        SW @ U[i] + ridge * prior[i]))
        J_new = np.array(rows)
        r = np.abs(U - J_new @ S)
        w = np.where(r <= threshold_px, 1.0, threshold_px / np.maximum(r, 1e-12))
        if np.allclose(J_new, J, rtol=1e-10, atol=1e-12):
            break
        J = J_new
    return J_new


def stalled(errors: list, steps: int) -> bool:
    """No 10 % progress over the last ``steps`` errors against all before them."""
    return len(errors) > steps and min(errors[-steps:]) > 0.9 * min(errors[:-steps])
