"""The servo supervisor: a thin LeafSystem around the look-and-move executor."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

from activeeye_drake.scenario import ServoConfig
from activeeye_drake.servo import CAMERAS, Controller, Look, LookAndMoveExecutor, Memory
from activeeye_drake.servo.look_validation import ValidationLimits
from activeeye_drake.servo.protocol import JacobianModel, LearningRequest
from activeeye_drake.timing import TimeAccount


class ServoSupervisor(LeafSystem):
    """Inputs: ``pseudo_image`` (PseudoImage), ``left_observation`` and
    ``right_observation`` (CameraObservation), ``arm_state`` (2 n for the
    arm's n joints, measured),
    ``contact`` (what of the task touches) and ``jacobian_model`` (the
    Jacobian estimator's JacobianModel). Outputs: ``X_WE_desired``
    (RigidTransform of the flange, orientation held),
    ``<camera>.pan_tilt_command`` (2), ``focal_length_command_mm`` (1),
    ``capture_request`` (1), ``learning`` (the LearningRequest for the
    estimator) and ``memory`` (the Memory, for reports).
    State: the Memory, advanced every ``config.tick_s`` by a periodic
    unrestricted update, which asks the Simulator to stop ``config.rest_s``
    after the trial has ended (done or failed), its commands held meanwhile
    so that the arm comes to rest."""

    def __init__(self, config: ServoConfig, zoom_rate_mm_per_s: float, controller: Controller,
                 control_plant, flange_frame: str, q_limits: tuple[np.ndarray, np.ndarray],
                 R_WE: RotationMatrix,
                 initial: Memory, timing: TimeAccount | None = None,
                 validation: ValidationLimits | None = None, final_move_error_m: float = 0.0,
                 pursuit_s: float = 0.0):
        """``control_plant``: the arm's own model, ``flange_frame`` its flange's
        name there; ``q_limits``: the joint limits differential IK keeps the arm inside;
        ``validation``: what looks are checked against (None: not checked);
        ``final_move_error_m``: where the arm ends its final move above the
        command (LookAndMoveExecutor)."""
        super().__init__()
        self._timing = timing if timing is not None else TimeAccount()
        self._logic = LookAndMoveExecutor(config, zoom_rate_mm_per_s, controller, validation,
                                          final_move_error_m, pursuit_s)
        self._rest_s = config.rest_s
        self._plant = control_plant
        self._plant_context = control_plant.CreateDefaultContext()
        self._flange = control_plant.GetFrameByName(flange_frame)
        self._joints = control_plant.num_positions()
        self._q_limits = q_limits
        self._R_WE = RotationMatrix(R_WE)
        self._pseudo = self.DeclareAbstractInputPort("pseudo_image", AbstractValue.Make(object()))
        self._obs = {c: self.DeclareAbstractInputPort(f"{c.split('_')[0]}_observation",
                                                      AbstractValue.Make(object()))
                     for c in CAMERAS}
        self._arm_state = self.DeclareVectorInputPort("arm_state", 2 * self._joints)
        self._contact = self.DeclareAbstractInputPort("contact", AbstractValue.Make(""))
        self._model = self.DeclareAbstractInputPort("jacobian_model",
                                                    AbstractValue.Make(JacobianModel()))
        self._memory = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclareAbstractOutputPort(
            "X_WE_desired", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose,
            prerequisites_of_calc={self.abstract_state_ticket(self._memory)})
        for c in CAMERAS:
            self.DeclareVectorOutputPort(
                f"{c}.pan_tilt_command", 2,
                lambda context, out, c=c: out.SetFromVector(self._m(context).pan_tilt_command[c]),
                prerequisites_of_calc={self.abstract_state_ticket(self._memory)})
        self.DeclareVectorOutputPort(
            "focal_length_command_mm", 1,
            lambda context, out: out.SetAtIndex(0, self._m(context).focal_command_mm),
            prerequisites_of_calc={self.abstract_state_ticket(self._memory)})
        self.DeclareVectorOutputPort(
            "capture_request", 1,
            lambda context, out: out.SetAtIndex(0, float(self._m(context).look_id)),
            prerequisites_of_calc={self.abstract_state_ticket(self._memory)})
        self.DeclareAbstractOutputPort(
            "learning", lambda: AbstractValue.Make(LearningRequest()),
            lambda context, out: out.set_value(self._m(context).learning),
            prerequisites_of_calc={self.abstract_state_ticket(self._memory)})
        self.DeclareStateOutputPort("memory", self._memory)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            period_sec=config.tick_s, offset_sec=config.tick_s, update=self._tick)
        # The same tick on demand, for the kinematic level's event-to-event runner.
        self.DeclareForcedUnrestrictedUpdateEvent(self._tick)

    @property
    def executor(self) -> LookAndMoveExecutor:
        return self._logic

    def memory(self, context) -> Memory:
        """The Memory in this system's context."""
        return self._m(context)

    def _m(self, context) -> Memory:
        return context.get_abstract_state(int(self._memory)).get_value()

    def set_memory(self, context, memory: Memory) -> None:
        context.get_mutable_abstract_state(int(self._memory)).set_value(memory)

    def TickInPlace(self, context) -> EventStatus:
        """The periodic tick, applied to ``context``'s own state rather than
        to a copy that then replaces it (two copies of the Memory saved):
        for a runner that owns the context and updates nothing else from it
        meanwhile (the kinematic level's)."""
        return self._tick(context, context.get_mutable_state())

    def _calc_pose(self, context, output):
        output.set_value(RigidTransform(self._R_WE, self._m(context).p_WE_command))

    def _tick(self, context, state):
        # The update's state starts as a copy of the context's: the memory is
        # advanced in place there.
        memory = state.get_mutable_abstract_state(int(self._memory)).get_mutable_value()
        if memory.finished:
            return self._after_the_end(memory, context.get_time())
        with self._timing.part("control"):
            x = self._arm_state.Eval(context)
            q, v = x[:self._joints], x[self._joints:]
            self._plant.SetPositions(self._plant_context, q)
            p_WE = self._flange.CalcPoseInWorld(self._plant_context).translation()
            # The logic reads a look only while it waits for one, and the
            # estimator's answer only when it may hand it on.
            look = self._look(context) if memory.pending == "look" else None
            model = self._model.Eval(context) if memory.pending in ("look", "model") else None
            self._logic.tick(memory, context.get_time(), look, q, v, self._q_limits, p_WE,
                             contact=self._contact.Eval(context), model=model)
        if memory.finished:
            return self._after_the_end(memory, context.get_time())
        return EventStatus.Succeeded()

    def _after_the_end(self, memory: Memory, t: float) -> EventStatus:
        if t - memory.stage_started_s >= self._rest_s - 1e-9:
            return EventStatus.ReachedTermination(self, f"trial ended: {memory.stage}")
        return EventStatus.Succeeded()

    def _look(self, context) -> Look:
        """The cameras' latest observations as one look; its time is the
        older camera's (NaN while one has delivered none)."""
        observations = {c: self._obs[c].Eval(context) for c in CAMERAS}
        times = {c: float(o.time_s) for c, o in observations.items()}
        pseudo = self._pseudo.Eval(context)
        return Look(
            time_s=min(times.values()) if all(np.isfinite(list(times.values()))) else np.nan,
            u=pseudo.u if pseudo.valid else None, u_reason=pseudo.reason,
            target_uv={c: o.target_uv if o.target.found else None
                       for c, o in observations.items()},
            target_reason={c: o.target.reason for c, o in observations.items()},
            target_size_px=observations["left_camera"].target.size_px,
            reference_uv={c: o.reference_uv if o.reference.found else None
                          for c, o in observations.items()},
            reference_reason={c: o.reference.reason for c, o in observations.items()},
            camera_time_s=times,
            target_sizes_px={c: o.target.size_px for c, o in observations.items()})
