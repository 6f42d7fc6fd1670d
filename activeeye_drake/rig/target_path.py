"""Where a moving target stands, and the force that keeps a free body on a
given path in a discrete plant (plain numbers in, plain numbers out)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform


def target_pose(X_W_start: RigidTransform, motion, t: float) -> RigidTransform:
    """The target disk's pose at ``t``: the pose its seed drew, translated by
    ``motion`` (a ``scenario.target_motion``) at ``t``."""
    return RigidTransform(X_W_start.rotation(), X_W_start.translation() + motion.offset_m(t))


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The axis times the angle (rad) of a rotation matrix (angles below pi)."""
    cos = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    angle = float(np.arccos(cos))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        return 0.5 * axis
    return angle / (2.0 * np.sin(angle)) * axis


def deadbeat_wrench(mass_kg: float, I_Bcm_W: np.ndarray, p_Wcm: np.ndarray, v_Wcm: np.ndarray,
                    R_WB: np.ndarray, w_WB: np.ndarray, p_Wcm_next: np.ndarray,
                    R_WB_hold: np.ndarray, h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(torque, force)`` at the centre of mass, world frame, that takes a
    free body (no other force on it) from its state now to ``p_Wcm_next``
    and ``R_WB_hold`` one step ``h_s`` later, in a discrete plant that
    updates the velocity first and the position from the new velocity
    (``v+ = v + h F/m``, ``p+ = p + h v+``). Exact for the translation; the
    rotation to first order (the gyroscopic term is left out: the body is
    held from turning)."""
    v_next = (np.asarray(p_Wcm_next, float) - p_Wcm) / h_s
    force = mass_kg * (v_next - v_Wcm) / h_s
    w_next = rotation_vector(R_WB_hold @ R_WB.T) / h_s
    torque = I_Bcm_W @ (w_next - w_WB) / h_s
    return torque, force
