"""The kinematic fidelity level's ideal arm and head, as plain functions:
where a commanded flange pose puts the arm's joints, and the joint-space
moves (``joint_profile``) that take the arm and the pan-tilt units there.

The arm goes where differential IK would take it, without the way there:
the joint angles nearest (in joint space) to where it is that put the flange
at its command, inside the joint bounds the servo keeps; a command it cannot
reach leaves it as near as those bounds allow, so the servo's reach check
names a joint limit or the reach as at the other levels.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

from activeeye_drake.fidelity.joint_profile import JointProfile, synchronised_profile

# The share of each arm joint's speed and acceleration limits a move uses
# (the share of the speed limits the other levels' differential IK is given).
ARM_LIMIT_SHARE = 0.5
# The pan-tilt units' angular acceleration, rad/s^2 (their model gives speed
# limits only; a small pan-tilt unit reaches its top speed in about 0.1 s).
PAN_TILT_ACCEL_RAD_S2 = 20.0
# Newton's iteration for the flange pose: at most this many steps, each
# joint moved at most MAX_STEP_RAD per step, stopping when the pose is this
# close (m, and rad).
IK_ITERATIONS = 50
MAX_STEP_RAD = 0.2
IK_TOLERANCE = 1e-10


def flange_pose_error(X_WE: RigidTransform, X_WE_goal: RigidTransform) -> np.ndarray:
    """``[rotation vector (rad), translation (m)]`` taking ``X_WE`` to the
    goal, both in the world frame (the order of a spatial velocity)."""
    R_error = RotationMatrix(X_WE_goal.rotation().matrix() @ X_WE.rotation().matrix().T)
    angle_axis = R_error.ToAngleAxis()
    return np.concatenate([angle_axis.angle() * angle_axis.axis(),
                           X_WE_goal.translation() - X_WE.translation()])


def solve_flange_pose(plant: MultibodyPlant, context, flange: Frame, X_WE_goal: RigidTransform,
                      q_start: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Joint angles (rad) near ``q_start`` that put ``flange`` at
    ``X_WE_goal``, inside ``[lower, upper]``: Newton's method on the flange's
    spatial velocity Jacobian, each step the least-norm one; a joint that
    reaches a bound stays there and the others go on without it, so a goal
    outside the bounds ends as near as they allow. ``context`` (the plant's)
    is overwritten."""
    q = np.clip(np.asarray(q_start, float), lower, upper)
    free = np.ones(q.size, bool)
    world = plant.world_frame()
    for _ in range(IK_ITERATIONS):
        plant.SetPositions(context, q)
        error = flange_pose_error(flange.CalcPoseInWorld(context), X_WE_goal)
        if np.abs(error).max() < IK_TOLERANCE or not free.any():
            break
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kQDot, flange,
                                              np.zeros(3), world, world)
        step = np.linalg.lstsq(J[:, free], error, rcond=None)[0]
        largest = np.abs(step).max()
        if largest > MAX_STEP_RAD:
            step *= MAX_STEP_RAD / largest
        q_next = q.copy()
        q_next[free] += step
        at_bound = (q_next <= lower) | (q_next >= upper)
        free &= ~at_bound
        q = np.clip(q_next, lower, upper)
    plant.SetPositions(context, q)
    return q


def arm_move(q_start: np.ndarray, q_end: np.ndarray, v_max: np.ndarray,
             a_max: np.ndarray) -> JointProfile:
    """The arm's move: every joint along one profile at ARM_LIMIT_SHARE of
    its speed and acceleration limits (rad/s, rad/s^2)."""
    return synchronised_profile(q_start, q_end, ARM_LIMIT_SHARE * np.asarray(v_max),
                                ARM_LIMIT_SHARE * np.asarray(a_max))


def pan_tilt_move(q_start: np.ndarray, q_command: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, v_max: np.ndarray) -> JointProfile:
    """A pan-tilt unit's move to its command (clamped to its joints' limits),
    at its joints' speed limits and PAN_TILT_ACCEL_RAD_S2."""
    goal = np.clip(np.asarray(q_command, float), lower, upper)
    return synchronised_profile(q_start, goal, v_max, np.full(goal.size, PAN_TILT_ACCEL_RAD_S2))
