"""The arm's inexactness between its controller and its joints (dynamic motion)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.rig.arm_effects import (backlash, flange_translational_jacobian,
                                             joint_offsets_rad, repeatability_offset_m,
                                             scatter_in_joints)
from activeeye_drake.scenario import ArmEffectsConfig


class ArmEffects(LeafSystem):
    """Sits between differential IK and the arm (see activeeye_drake.rig.arm_effects).

    Inputs: ``X_WE_desired`` (the supervisor's flange command: which scatter
    the move ends with), ``joint_positions`` (n, the arm's joints:
    differential IK's joint command), ``arm_state`` (2 n, the plant's).
    Outputs: ``position_command`` (n, what the joints' servos hold: the joint command plus the joints' zero
    offsets and the command's scatter, through each joint's play) and
    ``measured_state`` (2 n, what the arm's motor-side encoders report in the
    controller's zeros: its own command where the joints have settled, so the
    controller sees none of it). Discrete state: each joint's output after
    the play, updated every ``period_s``. Parameters: the trial's seed and
    its joint offsets. ``control_plant`` is the controller's arm model,
    ``flange_frame`` the name of its flange there."""

    def __init__(self, config: ArmEffectsConfig, period_s: float, control_plant,
                 flange_frame: str):
        super().__init__()
        self._config = config
        self._play = np.radians(config.backlash_deg)
        self._joints = joints = control_plant.num_positions()
        self._control = control_plant
        self._control_context = control_plant.CreateDefaultContext()
        self._flange = control_plant.GetFrameByName(flange_frame)
        self._pose_in = self.DeclareAbstractInputPort(
            "X_WE_desired", AbstractValue.Make(RigidTransform()))
        self._q_command = self.DeclareVectorInputPort("joint_positions", joints)
        self._state_in = self.DeclareVectorInputPort("arm_state", 2 * joints)
        self._seed = self.DeclareNumericParameter(BasicVector([0.0]))
        self._offsets = self.DeclareNumericParameter(BasicVector(np.zeros(joints)))
        self._output = self.DeclareDiscreteState(joints)
        inputs = {self.input_port_ticket(p.get_index()) for p in (self._pose_in, self._q_command)}
        self.DeclareVectorOutputPort(
            "position_command", joints, self._calc_command,
            prerequisites_of_calc={self.xd_ticket(), self.all_parameters_ticket(), *inputs})
        self.DeclareVectorOutputPort(
            "measured_state", 2 * joints, self._calc_measured,
            prerequisites_of_calc={self.xd_ticket(), self.all_parameters_ticket(), *inputs,
                                   self.input_port_ticket(self._state_in.get_index())})
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period_s, offset_sec=0.0,
                                                update=self._update)

    def SetUp(self, context, seed: int, q0: np.ndarray) -> np.ndarray:
        """A trial's draws (its seed, its joint offsets) and the joints'
        output standing at the controller's ``q0``; returns where the arm's
        joints stand (q0 plus the offsets)."""
        context.get_mutable_numeric_parameter(int(self._seed)).SetAtIndex(0, float(seed))
        offsets = joint_offsets_rad(seed, self._config.joint_offset_deg, self._joints)
        context.get_mutable_numeric_parameter(int(self._offsets)).SetFromVector(offsets)
        q_arm = np.asarray(q0, float) + offsets
        context.get_mutable_discrete_state(self._output).SetFromVector(q_arm)
        return q_arm

    def joint_offsets(self, context) -> np.ndarray:
        return context.get_numeric_parameter(int(self._offsets)).CopyToVector()

    def _drive(self, context) -> np.ndarray:
        q = self._q_command.Eval(context)
        drive = q + self.joint_offsets(context)
        if self._config.repeatability_mm:
            seed = int(context.get_numeric_parameter(int(self._seed)).GetAtIndex(0))
            scatter = repeatability_offset_m(seed, self._pose_in.Eval(context).translation(),
                                             self._config.repeatability_mm)
            J = flange_translational_jacobian(self._control, self._control_context,
                                              self._flange, q)
            drive = drive + scatter_in_joints(J, scatter)
        return drive

    def _played(self, context) -> np.ndarray:
        return backlash(self._drive(context), context.get_discrete_state(self._output).value(),
                        self._play)

    def _calc_command(self, context, output) -> None:
        output.SetFromVector(self._played(context))

    def _calc_measured(self, context, output) -> None:
        x = self._state_in.Eval(context)
        q, v = x[:self._joints], x[self._joints:]
        # The encoders read the drive in the controller's zeros (the joint
        # command, once settled); the link lags the drive by the play.
        measured = q + self._q_command.Eval(context) - self._played(context)
        output.SetFromVector(np.concatenate([measured, v]))

    def _update(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector(int(self._output)).SetFromVector(self._played(context))


class EncoderReadout(LeafSystem):
    """On ideal motion with arm effects, what the arm's encoders report
    (``measured_state``, 2 n): the joints as the runner's controller has them,
    set by the runner whenever it poses the arm (the plant's joints differ
    by what the effects add)."""

    def __init__(self, q0: np.ndarray):
        super().__init__()
        n = len(q0)
        self._state = self.DeclareNumericParameter(
            BasicVector(np.concatenate([np.asarray(q0, float), np.zeros(n)])))
        self.DeclareVectorOutputPort(
            "measured_state", 2 * n,
            lambda context, output: output.SetFromVector(
                context.get_numeric_parameter(int(self._state)).value()),
            prerequisites_of_calc={self.all_parameters_ticket()})

    def Set(self, context, q: np.ndarray, v: np.ndarray) -> None:
        context.get_mutable_numeric_parameter(int(self._state)).SetFromVector(
            np.concatenate([q, v]))
