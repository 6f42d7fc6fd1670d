"""A scenario's whole: the trial's randomisation and head turn, the campaign's
grid and sweep, and the Scenario that holds every section."""

import dataclasses as dc
import math

from pydrake.multibody.plant import MultibodyPlantConfig

from activeeye_drake.field_checks import (Check, at_least, checked, each_of, integer_at_least,
                                          number_range, one_of, positive, positive_integer, within)
from activeeye_drake.registry import ControlLaw, JacobianEstimatorConfig, default_control_law
from activeeye_drake.scenario.rig import (ArmConfig, ArmEffectsConfig, DiskConfig, HeadConfig,
                                          LensConfig, PerceptionConfig, PoseConfig, SensorConfig)
from activeeye_drake.scenario.servo_config import ServoConfig
from activeeye_drake.scenario.target_motion import Still, TargetMotion

# Campaign head modes.
HEADS = ("static", "fixating", "turned", "passive")
# How the arm, head and lenses move (the scenario's motion).
MOTIONS = ("dynamic", "ideal")


@dc.dataclass
class TrialRandomization:
    """What each trial draws from its seed (uniformly, within these ranges)."""

    # Target disk: position within +- this on each axis of target_disk_pose, m,
    # and turned by up to this much about a random axis, degrees.
    target_position_range_m: float = at_least(0.05, 0, "must be >= 0")
    target_tilt_range_deg: float = at_least(10.0, 0, "must be >= 0")
    # Reference corner's start: this far from the target corner, m, at this
    # elevation above the horizontal, degrees, to a random side (the paper's
    # set-up: to the head's left or right). With reference_azimuth_deg, in a
    # horizontal direction drawn from that range instead (degrees from the
    # head's right, +y, towards -x, away from the head and towards the
    # robot's base: [-180, 180] is all round);
    # a start whose disk would touch the target is drawn again.
    reference_distance_m: list[float] = number_range(lambda: [0.08, 0.15], 1e-3, 2.0)
    reference_elevation_deg: list[float] = number_range(lambda: [30.0, 60.0], -90.0, 90.0)
    reference_azimuth_deg: list[float] = number_range(list, -180.0, 180.0, may_be_empty=True)
    # Head mounting imperfections within +- these.
    cyclotorsion_deg: float = at_least(1.0, 0, "must be >= 0")
    tilt_difference_deg: float = at_least(0.5, 0, "must be >= 0")
    vertical_offset_mm: float = at_least(5.0, 0, "must be >= 0")
    focal_mismatch: float = within(0.02, 0, 1, open_high=True)


@dc.dataclass
class HeadTurnConfig:
    """A turn of one camera's pan-tilt unit during the servo, behind the
    method's back (a bumped head, a unit that slips): once the servo has been
    ``after_s`` in one of ``stages``, the unit's command is offset by
    ``turn_deg`` (pan, tilt) for the rest of the trial. Off while ``turn_deg``
    is zero; campaign head mode ``turned`` is the static head with this turn.
    The uncalibrated method's stages include approach and refine (after it
    learned J afresh near the target); the calibrated baseline's servo3d
    and refine3d (after its condition's zoom, re-calibration or fixation)."""

    camera: str = one_of("right_camera", ("left_camera", "right_camera"))
    turn_deg: list[float] = checked(default_factory=lambda: [0.0, 0.0], check=Check(
        lambda v: len(v) == 2 and all(abs(x) <= 10 for x in v) and all(map(math.isfinite, v)),
        "must be 2 angles within 10 deg"))
    stages: list[str] = dc.field(default_factory=lambda: ["approach"])
    after_s: float = at_least(0.6, 0)


@dc.dataclass
class TrialConfig:
    """One trial: randomised set-up, then the servo until done or failed."""

    randomization: TrialRandomization = dc.field(default_factory=TrialRandomization)
    head_turn: HeadTurnConfig = dc.field(default_factory=HeadTurnConfig)
    # Simulated time after which a trial that has not ended fails, s.
    max_sim_time_s: float = positive(90.0)
    # Wall-clock time after which a trial is stopped and fails as
    # "wall_time_limit" (a plugin's step that never returns, say), s. A
    # trial takes seconds: the limit is for what never ends.
    wall_time_limit_s: float = positive(600.0)
    # A target that moves (target_motion): once the servo has acquired it
    # (the uncalibrated law's refine converged at the approach point), hold
    # the reference corner there against it for this long before the final
    # move, s (0: no pursuit, the paper's task). A trial that pursues keeps
    # the ground-truth error over time (pursuit_path) and converges only if
    # its RMS over the hold lies inside the one-pixel bound.
    pursuit_s: float = at_least(0.0, 0, "must be >= 0")
    # The ground truth's samples of the pursuit, and of a moving target's
    # path, every this long, s.
    pursuit_sample_s: float = positive(0.1)


@dc.dataclass
class SweepConfig:
    """One scenario number run at several values: every cell of the grid runs
    at each value. ``parameter`` is a dotted scenario key, with ``[i]`` for an
    element of a list, e.g. ``servo.gain`` or ``trial.head_turn.turn_deg[1]``."""

    parameter: str = ""
    values: list[float] = dc.field(default_factory=list)


@dc.dataclass
class CampaignConfig:
    """The grid of trials a campaign runs (the paper's section 4 by default)."""

    # Control laws, tagged as servo.controller: [!Uncalibrated {},
    # !Calibrated {condition: after_zoom}, ...]. A law that does not learn J
    # runs with the static head only (and turned, behind its back): its
    # fixation is one of its conditions.
    methods: list[ControlLaw] = dc.field(default_factory=lambda: [default_control_law()])
    # Head modes: "static", "fixating" and/or "turned" (the static head with
    # trial.head_turn applied mid-servo, behind the method's back).
    heads: list[str] = each_of(lambda: ["static", "fixating"], HEADS)
    # Jacobian estimators: every uncalibrated cell runs once with each (empty:
    # servo.estimator only). YAML tags, e.g. [!Broyden {}, !Rls {forgetting: 0.9}].
    estimators: list[JacobianEstimatorConfig] = dc.field(default_factory=list)
    # A sweep of one scenario number (empty parameter: none).
    sweep: SweepConfig = dc.field(default_factory=SweepConfig)
    # Final focal lengths, mm.
    focal_lengths_mm: list[float] = dc.field(default_factory=lambda: [25.0, 35.0, 45.0])
    # Trials per cell; trial i of every cell uses seed first_seed + i, so each
    # target placement is run in every cell, as the paper did.
    trials_per_cell: int = positive_integer(50)
    # Fewer (or more) trials per cell for some laws, by tag: {Ibvs: 10} runs
    # seeds first_seed .. first_seed + 9 in each of that law's cells, the
    # same seeds as the others' first ten (a costly level's extra law).
    trials_per_law: dict[str, int] = dc.field(default_factory=dict)
    first_seed: int = integer_at_least(0, 0)


@dc.dataclass
class Scenario:
    """One simulated experiment of the active stereo rig."""

    # The seed `activeeye trial` runs when no --seed is given (a trial's
    # randomness comes from its seed alone; campaigns use campaign.first_seed).
    random_seed: int = integer_at_least(0, 0)
    # Simulated time a plain run lasts, s.
    simulation_duration_s: float = at_least(2.0, 0, "must be >= 0")
    # How the arm, head and lenses move: "dynamic" (the MultibodyPlant's
    # dynamics under the joints' PD servos, integrated step by step) or
    # "ideal" (each move exact, along a joint-space profile at the joints'
    # limits, simulated from one event to the next: activeeye_drake/fidelity/kinematic.py).
    # Images are rendered with either (sensor.fidelity).
    motion: str = one_of("dynamic", MOTIONS)
    # The physics: a discrete plant at 200 Hz with SAP (needed for plant PD:
    # SAP treats the joint servos implicitly, so the stiff arm is stable at
    # this step; the arm holds its pose and moves as at 1 kHz, see
    # tests/test_arm_and_simulation.py). At 10 ms the vertical error grew
    # (projected level, 20 seeds: Z RMS 0.069 -> 0.115 mm at 25 mm).
    plant_config: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=0.005, discrete_contact_approximation="sap"))
    # Give the plant collision geometry: the arm's, the room's and the
    # disks' (so contact between them exerts forces). With it every physics
    # step runs contact queries and moves every geometry in the renderers:
    # 0.083-0.180 s of wall time per simulated second against 0.034-0.046 s
    # without (three runs of analysis/benchmarks/trial_timing.py). Without
    # it the disks' collision geometry belongs to SceneGraph alone: contact
    # between them is detected once per supervisor tick, and ends the trial
    # as `contact`, with no force.
    collision_geometry: bool = False
    arm: ArmConfig = dc.field(default_factory=ArmConfig)
    head: HeadConfig = dc.field(default_factory=HeadConfig)
    lens: LensConfig = dc.field(default_factory=LensConfig)
    sensor: SensorConfig = dc.field(default_factory=SensorConfig)
    perception: PerceptionConfig = dc.field(default_factory=PerceptionConfig)
    servo: ServoConfig = dc.field(default_factory=ServoConfig)
    trial: TrialConfig = dc.field(default_factory=TrialConfig)
    campaign: CampaignConfig = dc.field(default_factory=CampaignConfig)
    disk: DiskConfig = dc.field(default_factory=DiskConfig)
    arm_effects: ArmEffectsConfig = dc.field(default_factory=ArmEffectsConfig)
    # Pose of the target disk's centre frame (+x out of its face).
    target_disk_pose: PoseConfig = dc.field(
        default_factory=lambda: PoseConfig(xyz_m=[0.75, 0.0, 0.42]))
    # How the target moves from the pose its seed drew (scenario.target_motion:
    # !Still {}, the paper's, or !Line, !Circle, !Jump).
    target_motion: TargetMotion = dc.field(default_factory=Still)
