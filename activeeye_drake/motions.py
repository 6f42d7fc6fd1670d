"""How the arm, head and lenses move (the scenario's ``motion``), each one
class knowing what it adds to the Diagram and how its trial is run:

- :class:`DynamicMotion` (``dynamic``): the MultibodyPlant's dynamics under
  the joints' PD servos with gravity compensation, differential IK between
  the servo's flange command and the arm, a Simulator advancing it all;
- :class:`IdealMotion` (``ideal``): no servos and no differential IK, each
  move exact along a joint-space profile, the trial advanced from one event
  to the next by :class:`activeeye_drake.fidelity.kinematic.KinematicRunner`.

``motion_of(level)`` gives a level's; a third motion is one class more,
registered by its name.
"""

from __future__ import annotations

import dataclasses as dc
import typing

import numpy as np
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsIntegrator
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.primitives import StateInterpolatorWithDiscreteDerivative

from activeeye_drake.fidelity.kinematic import KinematicRunner
from activeeye_drake.fidelity.levels import Level
from activeeye_drake.systems.arm_effects import ArmEffects, EncoderReadout

# Differential IK's own step, s.
DIFF_IK_TIME_STEP_S = 0.01
# Drake's SAP solver (1.51) can fail to converge on a step that starts
# within round-off of rest: every joint at its PD set point, speeds of
# 1e-12..1e-8 (found in workspace trials with the arm and head held still
# through a long zoom; the plant alone, its inputs fixed, fails from that
# state, and succeeds with the speeds set to zero or the arm's set slightly
# off). A plant whose every speed is below this is at rest for that purpose.
AT_REST_SPEED = 1e-6
# How many such resets one advance may make before the failure is raised.
MAX_REST_RESETS = 20


@dc.dataclass
class ArmWiring:
    """What a motion put between the supervisor's flange command and the arm."""

    # Differential IK (None on ideal motion: the runner solves each move).
    diff_ik: DifferentialInverseKinematicsIntegrator | None = None
    # Between differential IK and the joints where the scenario has arm
    # effects (dynamic motion).
    arm_effects: ArmEffects | None = None
    # What the encoders read where the runner applies the arm effects itself
    # (ideal motion).
    encoders: EncoderReadout | None = None


class Motion:
    """How a trial's arm, head and lenses move."""

    name: typing.ClassVar[str] = ""
    # Whether a Simulator advances the trial (its periodic events, Meshcat,
    # the look recorder, run_trial's ``during``).
    simulated: typing.ClassVar[bool] = True

    def add_arm_servo(self, builder, plant: MultibodyPlant, arm, time_step_s: float,
                      joints: int) -> None:
        """What holds the arm (its model instance, of ``joints`` joints) at its
        command (``arm.position_command``), if anything."""

    def add_pan_tilt_servo(self, builder, plant: MultibodyPlant, unit, camera: str,
                           time_step_s: float) -> None:
        """What holds a pan-tilt unit at its command
        (``<camera>.pan_tilt_command``), if anything."""

    def add_arm_driver(self, builder, control_plant: MultibodyPlant, flange,
                       parameters) -> DifferentialInverseKinematicsIntegrator | None:
        """What turns the flange command into joint commands, if anything."""
        return None

    def wire_arm(self, builder, scenario, supervisor, rig_diagram, control_plant,
                 flange_frame: str, q0: np.ndarray, diff_ik) -> ArmWiring:
        """The flange command to the arm, and the arm's state to the supervisor
        (``flange_frame``: the flange's name in ``control_plant``)."""
        raise NotImplementedError

    def connect_pan_tilt(self, builder, command, rig_diagram, camera: str) -> None:
        """A camera's pan-tilt command (an output port) to the rig, if it takes one."""

    def advance(self, trial, seed: int, context, end_s: float, monitor, during) -> int:
        """Runs the set-up ``context`` to the trial's end (or ``end_s``):
        ``monitor(context)`` after each step in which J may have been
        learned, ``during(trial, context)`` every 0.1 s where the motion is
        simulated. Returns how often the solver was restarted at rest."""
        raise NotImplementedError


class DynamicMotion(Motion):
    """The plant's dynamics under PD servos, differential IK, a Simulator."""

    name = "dynamic"
    simulated = True

    def add_arm_servo(self, builder, plant, arm, time_step_s, joints):
        # Exact gravity compensation of every body (the IIWA's and the UR5e's
        # own controllers do this); the plant's PD servos then hold the commanded positions.
        gravity = builder.AddNamedSystem(
            "gravity_compensation",
            InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
        builder.Connect(gravity.get_output_port_generalized_force(),
                        plant.get_applied_generalized_force_input_port())
        command = builder.AddNamedSystem(
            "arm.command_to_desired_state",
            StateInterpolatorWithDiscreteDerivative(joints, time_step_s,
                                                    suppress_initial_transient=True))
        builder.Connect(command.get_output_port(), plant.get_desired_state_input_port(arm))
        builder.ExportInput(command.get_input_port(), "arm.position_command")

    def add_pan_tilt_servo(self, builder, plant, unit, camera, time_step_s):
        pan_tilt = builder.AddNamedSystem(
            f"{camera}.pan_tilt_command_to_desired_state",
            StateInterpolatorWithDiscreteDerivative(2, time_step_s,
                                                    suppress_initial_transient=True))
        builder.Connect(pan_tilt.get_output_port(), plant.get_desired_state_input_port(unit))
        builder.ExportInput(pan_tilt.get_input_port(), f"{camera}.pan_tilt_command")

    def add_arm_driver(self, builder, control_plant, flange, parameters):
        return builder.AddNamedSystem("diff_ik", DifferentialInverseKinematicsIntegrator(
            control_plant, control_plant.world_frame(), flange, DIFF_IK_TIME_STEP_S,
            parameters))

    def wire_arm(self, builder, scenario, supervisor, rig_diagram, control_plant, flange_frame,
                 q0, diff_ik):
        s, d = supervisor, rig_diagram
        # What makes the arm inexact, between differential IK and the joints.
        arm_effects = None
        state_for_supervisor = d.GetOutputPort("arm.state")
        if scenario.arm_effects.any:
            arm_effects = builder.AddNamedSystem("arm_effects", ArmEffects(
                scenario.arm_effects, scenario.plant_config.time_step, control_plant,
                flange_frame))
            builder.Connect(s.GetOutputPort("X_WE_desired"),
                            arm_effects.GetInputPort("X_WE_desired"))
            builder.Connect(d.GetOutputPort("arm.state"), arm_effects.GetInputPort("arm_state"))
            state_for_supervisor = arm_effects.GetOutputPort("measured_state")
        builder.Connect(s.GetOutputPort("X_WE_desired"), diff_ik.GetInputPort("X_AE_desired"))
        joints = diff_ik.GetOutputPort("joint_positions")
        if arm_effects is not None:
            builder.Connect(joints, arm_effects.GetInputPort("joint_positions"))
            joints = arm_effects.GetOutputPort("position_command")
        builder.Connect(joints, d.GetInputPort("arm.position_command"))
        builder.Connect(state_for_supervisor, s.GetInputPort("arm_state"))
        return ArmWiring(diff_ik=diff_ik, arm_effects=arm_effects)

    def connect_pan_tilt(self, builder, command, rig_diagram, camera):
        builder.Connect(command, rig_diagram.GetInputPort(f"{camera}.pan_tilt_command"))

    def advance(self, trial, seed, context, end_s, monitor, during):
        simulator = Simulator(trial.diagram, context)
        simulator.set_monitor(monitor)
        if trial.look_recorder is not None:
            trial.look_recorder.reset(context)
        simulator.Initialize()
        rest_resets = 0
        if during is None:
            _, rest_resets = advance_to(simulator, trial.rig.plant, end_s)
        else:
            while context.get_time() < end_s:
                status, resets = advance_to(simulator, trial.rig.plant,
                                            min(end_s, context.get_time() + 0.1))
                rest_resets += resets
                during(trial, context)
                if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                    break
        if trial.rig.meshcat_visualizer is not None:
            # The trial's last instant, so that a replay's timeline reaches its end.
            trial.diagram.ForcedPublish(context)
        return rest_resets


class IdealMotion(Motion):
    """Each move exact, from one event to the next (kinematic.py)."""

    name = "ideal"
    simulated = False

    def wire_arm(self, builder, scenario, supervisor, rig_diagram, control_plant, flange_frame,
                 q0, diff_ik):
        # The runner poses the arm itself, applying the arm effects, and
        # tells the supervisor what the encoders read.
        if not scenario.arm_effects.any:
            builder.Connect(rig_diagram.GetOutputPort("arm.state"),
                            supervisor.GetInputPort("arm_state"))
            return ArmWiring()
        encoders = builder.AddNamedSystem("arm_encoders", EncoderReadout(q0))
        builder.Connect(encoders.GetOutputPort("measured_state"),
                        supervisor.GetInputPort("arm_state"))
        return ArmWiring(encoders=encoders)

    def advance(self, trial, seed, context, end_s, monitor, during):
        if during is not None:
            raise ValueError("run_trial's during needs a Simulator: not on ideal motion")
        KinematicRunner(trial, seed).run(context, end_s, after_learning=monitor)
        return 0


# The motions by the name the scenario's ``motion`` gives them.
MOTIONS: dict[str, type] = {m.name: m for m in (DynamicMotion, IdealMotion)}


def motion_of(level: Level) -> Motion:
    """The motion a level's trials run with."""
    return MOTIONS[level.motion]()


def advance_to(simulator: Simulator, plant: MultibodyPlant,
               t: float) -> tuple[object, int]:
    """``simulator.AdvanceTo(t)``. When the discrete solver fails to
    converge with the whole plant at rest (every speed below
    ``AT_REST_SPEED``), the plant's speeds are set to zero, the simulator is
    initialised again at the failed step's time (the state held there: a
    5 ms pause of a plant at rest) and the advance goes on. Returns the
    status and the number of such resets; any other failure is raised."""
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    resets = 0
    while True:
        try:
            return simulator.AdvanceTo(t), resets
        except RuntimeError as error:
            v = plant.GetVelocities(plant_context)
            if ("SAP solver failed to converge" not in str(error) or resets >= MAX_REST_RESETS
                    or not np.abs(v).max() < AT_REST_SPEED):
                raise
            plant.SetVelocities(plant_context, np.zeros_like(v))
            simulator.Initialize()
            resets += 1
