"""The target disk's motorised stage: moves the free target body along
``scenario.target_motion`` in the physics plant."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import LeafSystem

from activeeye_drake.rig.target_path import deadbeat_wrench, target_pose


class TargetStage(LeafSystem):
    """Inputs ``body_poses`` and ``body_spatial_velocities`` (the plant's);
    output ``applied_spatial_force`` (for the plant's input of that name):
    the force and torque at the target disk's centre of mass that bring it,
    in one plant step, to where ``motion`` has it at the step's end
    (:func:`~activeeye_drake.rig.target_path.deadbeat_wrench`), its
    orientation held: the stage of a perfect servo, and the target's pose
    at every step is its path's. Its start pose is a parameter of the
    context (:meth:`SetStart`: the seed's draw). On ideal motion nothing
    steps the plant: the runner writes :meth:`pose_at` into it."""

    def __init__(self, plant: MultibodyPlant, motion, body_name: str = "target_disk"):
        super().__init__()
        self.motion = motion
        body = plant.GetBodyByName(body_name)
        self._body_index = body.index()
        M_BBo_B = body.default_spatial_inertia()
        self._mass = float(M_BBo_B.get_mass())
        self._p_BoBcm_B = np.array(M_BBo_B.get_com())
        self._I_Bcm_B = M_BBo_B.Shift(self._p_BoBcm_B).CalcRotationalInertia().CopyToFullMatrix3()
        self._h = plant.time_step()
        # Where it starts unless a trial sets it (SetStart): the target's
        # configured pose (scenario.target_disk_pose, the plant's default).
        self._start = self.DeclareAbstractParameter(AbstractValue.Make(
            plant.GetDefaultFloatingBaseBodyPose(body)))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate())
        self.DeclareAbstractOutputPort(
            "applied_spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_force)

    def SetStart(self, context, X_W_start: RigidTransform) -> None:
        """The pose the target starts from (its path is relative to it)."""
        context.get_mutable_abstract_parameter(int(self._start)).set_value(X_W_start)

    def start(self, context) -> RigidTransform:
        return context.get_abstract_parameter(int(self._start)).get_value()

    def pose_at(self, context, t: float) -> RigidTransform:
        """The target disk's pose on its path at ``t``."""
        return target_pose(self.start(context), self.motion, t)

    def _calc_force(self, context, output) -> None:
        X_WB = self._poses.Eval(context)[int(self._body_index)]
        V_WB = self._velocities.Eval(context)[int(self._body_index)]
        R_WB = X_WB.rotation().matrix()
        p_Wcm = X_WB @ self._p_BoBcm_B
        w_WB = V_WB.rotational()
        v_Wcm = V_WB.translational() + np.cross(w_WB, R_WB @ self._p_BoBcm_B)
        X_next = self.pose_at(context, context.get_time() + self._h)
        torque, force = deadbeat_wrench(
            self._mass, R_WB @ self._I_Bcm_B @ R_WB.T, p_Wcm, v_Wcm, R_WB, w_WB,
            X_next @ self._p_BoBcm_B, X_next.rotation().matrix(), self._h)
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._body_index
        applied.p_BoBq_B = self._p_BoBcm_B
        applied.F_Bq_W = SpatialForce(torque, force)
        output.set_value([applied])
