"""What makes a real arm inexact, as plain functions: its positioning
repeatability, a kinematic model error between its controller and itself,
and joint backlash (``scenario.arm_effects``; all off by default).

- **Repeatability** (ISO 9283's pose repeatability RP: the radius, mean plus
  three standard deviations, of the attained positions about their centre
  for one commanded pose): each distinct flange command is reached with a
  fixed scatter, isotropic and normal with per-axis sigma RP / 3.62 (for a
  3-D isotropic normal the distance from the centre has mean 1.596 sigma and
  standard deviation 0.673 sigma: RP = 3.62 sigma), drawn from the trial's
  seed and the command itself, so a command given twice is reached at the
  same point (the scatter a new command draws is new). It is added to the
  joints (the least-norm joint motion that moves the flange by it), and the
  encoders do not see it: the controller believes it reached its command.
- **Model error**: the controller's zero of each joint differs from the
  arm's by an angle drawn per trial (normal, ``joint_offset_deg`` sigma): the
  arm stands at the controller's joint command plus that offset, so its
  flange is where the controller's model does not put it (a kinematic
  calibration error).
- **Backlash**: each joint's output lags its drive by up to half its play
  (``backlash_deg``): the classic play operator, which moves the output only
  where the drive has moved beyond half the play from it, so a joint that
  reverses stops short of its command by the play.
"""

from __future__ import annotations

import hashlib

import numpy as np

# ISO 9283 RP over the per-axis sigma of a 3-D isotropic normal scatter:
# E|x| + 3 std|x| = (1.596 + 3 x 0.673) sigma.
RP_PER_SIGMA = 1.5958 + 3.0 * 0.6734
# Commands closer than this are the same command, m (the supervisor's
# commands are exact copies; this only absorbs float noise).
SAME_COMMAND_M = 1e-9


def repeatability_sigma_m(repeatability_mm: float) -> float:
    """The per-axis sigma of the scatter that gives ISO 9283 RP ``repeatability_mm``, m."""
    return repeatability_mm / 1000.0 / RP_PER_SIGMA


def repeatability_offset_m(seed: int, p_WE_command_m: np.ndarray,
                           repeatability_mm: float) -> np.ndarray:
    """Where the arm ends a move to this flange command, relative to it, m:
    a draw of the scatter seeded by the trial's seed and the command."""
    if repeatability_mm == 0.0:
        return np.zeros(3)
    key = np.round(np.asarray(p_WE_command_m, float) / SAME_COMMAND_M).astype(np.int64)
    digest = hashlib.sha256(key.tobytes()).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4)]
    rng = np.random.default_rng([int(seed), 7, *words])
    return rng.normal(0.0, repeatability_sigma_m(repeatability_mm), 3)


def scatter_in_joints(J_translational: np.ndarray, offset_m: np.ndarray) -> np.ndarray:
    """The least-norm joint motion that moves the flange by ``offset_m``
    (its translational Jacobian, 3 x n, at the arm's joints), rad."""
    J = np.asarray(J_translational, float)
    return J.T @ np.linalg.solve(J @ J.T, np.asarray(offset_m, float))


def flange_translational_jacobian(plant, context, flange_frame, q: np.ndarray) -> np.ndarray:
    """The flange origin's translational Jacobian (3 x n, n joints) of the controller's
    arm model at ``q`` (``plant`` the arm alone, its context ``context``)."""
    from pydrake.multibody.tree import JacobianWrtVariable
    plant.SetPositions(context, q)
    return plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kQDot, flange_frame, np.zeros(3),
        plant.world_frame(), plant.world_frame())


def joint_offsets_rad(seed: int, joint_offset_deg: float, joints: int) -> np.ndarray:
    """The arm's joint zeros minus its controller's, drawn for a trial, rad."""
    if joint_offset_deg == 0.0:
        return np.zeros(joints)
    rng = np.random.default_rng([int(seed), 8])
    return rng.normal(0.0, np.radians(joint_offset_deg), joints)


def backlash(drive: np.ndarray, output: np.ndarray, play_rad: float) -> np.ndarray:
    """The play operator: a joint's output after its drive moved to
    ``drive``, from ``output``; it stays unless the drive is more than half
    the play away, and then trails the drive by half the play."""
    half = 0.5 * play_rad
    drive = np.asarray(drive, float)
    return np.clip(np.asarray(output, float), drive - half, drive + half)


class IdealArmEffects:
    """The same effects for ideal motion's runner (kinematic.py), which poses
    the arm itself: the joints posed at the controller's angles plus the
    offsets and the current command's scatter, through the play.
    ``jacobian(q)`` is the controller's flange Jacobian (3 x n) at ``q``."""

    def __init__(self, repeatability_mm: float, joint_offset_deg: float, backlash_deg: float,
                 seed: int, q0: np.ndarray, jacobian):
        self.repeatability_mm, self.seed = repeatability_mm, int(seed)
        self.offsets = joint_offsets_rad(seed, joint_offset_deg, len(q0))
        self.play_rad = np.radians(backlash_deg)
        self.jacobian = jacobian
        self.scatter_m = np.zeros(3)
        self.output = np.asarray(q0, float) + self.offsets

    def command(self, p_WE_command_m: np.ndarray) -> None:
        """A new flange command: the scatter its move will end with."""
        self.scatter_m = repeatability_offset_m(self.seed, p_WE_command_m,
                                                self.repeatability_mm)

    def joints(self, q_controller: np.ndarray, commit: bool = True) -> np.ndarray:
        """Where the arm's joints stand when its controller has them at
        ``q_controller``; ``commit`` keeps the play's state (a probe of a
        pose along a move does not)."""
        q = np.asarray(q_controller, float)
        drive = q + self.offsets
        if self.scatter_m.any():
            drive = drive + scatter_in_joints(self.jacobian(q), self.scatter_m)
        played = backlash(drive, self.output, self.play_rad)
        if commit:
            self.output = played
        return played
