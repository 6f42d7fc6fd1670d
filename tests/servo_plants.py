"""Plants for the servo's fast tests, without Drake or rendering.

``PinholeHead`` is two pinhole cameras on pan-tilt units, 2 m from the
target, with zoom: it turns the world into looks (the corners' images, the
pseudo-image of eq. 1, the target's apparent size), with Gaussian noise. The
arm reaches every command at once. ``run_servo`` closes the executor and a
controller around it, tick by tick, as the supervisor does in the Diagram,
and answers the controller's learning steps between ticks, as the estimator
block does.
"""

from __future__ import annotations

import numpy as np

from activeeye_drake.rig.pseudo_image import compute_pseudo_image
from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo import CAMERAS, Look, LookAndMoveExecutor, Memory, new_memory
from activeeye_drake.servo.estimators import learn
from activeeye_drake.servo.protocol import JacobianModel

PIXEL_PITCH_MM = 0.010
WIDTH_PX, HEIGHT_PX = 640, 480
DISK_SIZE_M = 0.09


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def look_at(position: np.ndarray, aim: np.ndarray) -> np.ndarray:
    """R_WC of a camera at ``position`` whose optical axis (+z) points at
    ``aim``, image x to the right and y down (world Z up)."""
    z = (aim - position) / np.linalg.norm(aim - position)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class PinholeHead:
    """The stereo head of the paper's geometry (world X towards the head)."""

    def __init__(self, target_m, noise_px: float = 0.05, seed: int = 0,
                 focal_mm: float = 25.0, right_focal_scale: float = 1.0):
        self.T = np.asarray(target_m, float)
        self.noise_px = noise_px
        self.rng = np.random.default_rng(seed)
        self.focal_mm = focal_mm
        self.focal_scale = {"left_camera": 1.0, "right_camera": right_focal_scale}
        self.position = {"left_camera": np.array([2.75, 0.47, 0.75]),
                         "right_camera": np.array([2.75, -0.47, 0.75])}
        # Aimed slightly off the target, as a head left by its last task is.
        aim = self.T + np.array([0.0, 0.03, 0.05])
        self.R0 = {c: look_at(p, aim) for c, p in self.position.items()}
        self.pan_tilt = {c: np.zeros(2) for c in CAMERAS}
        # A turn the servo does not know about (pan, tilt), rad.
        self.hidden_turn = {c: np.zeros(2) for c in CAMERAS}

    def R_WC(self, camera: str) -> np.ndarray:
        pan, tilt = self.pan_tilt[camera] + self.hidden_turn[camera]
        return rotation_z(pan) @ self.R0[camera] @ rotation_x(tilt)

    def f_px(self, camera: str) -> float:
        return self.focal_scale[camera] * self.focal_mm / PIXEL_PITCH_MM

    def project(self, camera: str, p_W: np.ndarray) -> np.ndarray:
        """Centred image coordinates (px, v down) of a world point, noise-free."""
        p_C = self.R_WC(camera).T @ (np.asarray(p_W, float) - self.position[camera])
        return self.f_px(camera) * p_C[:2] / p_C[2]

    def pseudo_image(self, F: np.ndarray) -> np.ndarray:
        """u of eq. (1) for the reference corner at ``F``, noise-free."""
        p = {(c, n): self.project(c, x) for c in CAMERAS for n, x in (("t", self.T), ("f", F))}
        return compute_pseudo_image(p["left_camera", "t"], p["left_camera", "f"],
                                    p["right_camera", "t"], p["right_camera", "f"],
                                    min_abs_v_px=0.0).u

    def true_jacobian(self, F: np.ndarray, step_m: float = 1e-4) -> np.ndarray:
        """J of u = J (T - F), by central differences in F."""
        return np.column_stack([-(self.pseudo_image(F + step_m * e)
                                  - self.pseudo_image(F - step_m * e)) / (2 * step_m)
                                for e in np.eye(3)])

    def look(self, t: float, F: np.ndarray) -> Look:
        uv, reasons = {}, {}
        for c in CAMERAS:
            for name, p in (("target", self.T), ("reference", F)):
                x = self.project(c, p) + self.noise_px * self.rng.normal(size=2)
                inside = abs(x[0]) < WIDTH_PX / 2 - 10 and abs(x[1]) < HEIGHT_PX / 2 - 10
                uv[c, name] = x if inside else None
                reasons[c, name] = "" if inside else "out_of_view"
        if all(uv[c, n] is not None for c in CAMERAS for n in ("target", "reference")):
            pseudo = compute_pseudo_image(uv["left_camera", "target"],
                                          uv["left_camera", "reference"],
                                          uv["right_camera", "target"],
                                          uv["right_camera", "reference"], time_s=t)
            u, reason = (pseudo.u, "") if pseudo.valid else (None, pseudo.reason)
        else:
            u, reason = None, "a corner is not seen"
        depth = (self.R_WC("left_camera").T @ (self.T - self.position["left_camera"]))[2]
        size = self.f_px("left_camera") * DISK_SIZE_M / depth
        size *= 1.0 + 0.001 * self.rng.normal()
        return Look(time_s=t, u=u, u_reason=reason,
                    target_uv={c: uv[c, "target"] for c in CAMERAS},
                    target_reason={c: reasons[c, "target"] for c in CAMERAS},
                    target_size_px=size,
                    reference_uv={c: uv[c, "reference"] for c in CAMERAS})


def run_servo(controller, head: PinholeHead, config: ServoConfig, F0: np.ndarray,
              during=None, max_s: float = 120.0) -> Memory:
    """Runs ``controller`` under the executor on ``head`` until it ends.
    ``during(memory, head)`` is called every tick (to perturb the head)."""
    memory = new_memory(controller, F0, {c: np.zeros(2) for c in CAMERAS}, head.focal_mm)
    executor = LookAndMoveExecutor(config, 20.0, controller)
    q_limits = (-np.ones(7), np.ones(7))
    model = JacobianModel()
    t = 0.0
    while not memory.finished and t < max_s:
        t += config.tick_s
        head.focal_mm = memory.focal_command_mm
        head.pan_tilt = {c: np.array(v) for c, v in memory.pan_tilt_command.items()}
        if during is not None:
            during(memory, head)
        F = memory.p_WE_command
        look = head.look(t, F) if memory.pending == "look" else None
        executor.tick(memory, t, look, np.zeros(7), np.zeros(7), q_limits, F, model=model)
        # The estimator block's part, between ticks.
        request = memory.learning
        if request.number > model.learned:
            model = JacobianModel(request.number,
                                  learn(controller.estimator, model.estimate, request.step))
    return memory
