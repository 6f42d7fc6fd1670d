"""The servo's section of a scenario: what the look-and-move executor shares
with every control law, the law and the Jacobian estimator by tag (the
registry's), and where a law's knobs moved to."""

import dataclasses as dc

from activeeye_drake.field_checks import Check, at_least, finite, integer_at_least, positive
from activeeye_drake.registry import (ControlLaw, JacobianEstimatorConfig, control_laws,
                                      default_control_law, default_jacobian_estimator)


def estimator_name(config: JacobianEstimatorConfig) -> str:
    """What records and pages call an estimator (``JacobianEstimatorConfig.name``)."""
    return config.name()


def law_variant(method: str) -> "ControlLaw | None":
    """The registered law's configuration that records name ``method``
    (None: a law not registered in this process)."""
    for law in control_laws():
        for variant in law.variants():
            if variant.method_name() == method:
                return variant
    return None


def law_of_method(method: str) -> type | None:
    """The registered law one of whose configurations records name
    ``method`` (None: a law not registered in this process)."""
    variant = law_variant(method)
    return None if variant is None else type(variant)


def method_names() -> list[str]:
    """Every registered law's method names, in reading order."""
    return [v.method_name() for law in control_laws() for v in law.variants()]


def default_method() -> str:
    """What records call the default law (the registry's default) as it is
    configured unless a scenario says otherwise."""
    return default_control_law().method_name()


# Keys that left servo for the law that reads them (a law's own knobs live in
# its config): key -> the tags whose configs hold it now.
MOVED_SERVO_KEYS = {
    "calibration_cube_m": ("Calibrated", "Ibvs"), "converged_m": ("Calibrated", "Ibvs"),
    "zoom_step_mm": ("Uncalibrated",), "probe_step_m": ("Uncalibrated",),
    "zoom_trigger_px": ("Uncalibrated",), "max_condition": ("Uncalibrated",),
    "wide_search": ("Uncalibrated",), "max_recoveries": ("Uncalibrated",),
}


@dc.dataclass
class ServoConfig:
    """What the look-and-move executor shares with every control law: the
    law itself, its goal (final focal length, fixation, the approach offset),
    its step rule, settling, time-outs, look validation and reach. A law's
    own knobs are its config's fields (``!Uncalibrated {zoom_step_mm: 10}``)."""

    # The control law, by tag: !Uncalibrated {} (the paper's method),
    # !Calibrated {condition: ...} (the baseline the paper argues against:
    # projection matrices fitted once, triangulation) or !Ibvs {condition:
    # ...} (image-based visual servoing on the same calibration); see each
    # law's module in servo/.
    controller: ControlLaw = dc.field(default_factory=default_control_law)
    # Focal length the lenses end at, mm (they start at lens.initial_focal_length_mm).
    final_focal_length_mm: float = 25.0
    # Turn the cameras to fixate the target after the zoom (else the head is
    # static after the search stage).
    fixate: bool = False
    # The reference corner approaches the point this far above the target
    # corner, so neither disk hides the other's corner, m.
    approach_offset_m: float = at_least(0.0015, 0)
    # Fraction of the estimated remaining move taken per step, and its cap.
    gain: float = positive(0.7, also=(Check(lambda v: v <= 1, "must lie in (0, 1]"),))
    max_step_m: float = positive(0.03)
    # Converged (switch visual feedback off, make the final move) below this, px.
    converged_px: float = positive(0.3)
    # How J is learned from the servo's own steps, by tag: !Broyden {} (the
    # default), !Rls {}, !Kalman {}, !ReprobeOnly {}, !Robust {} (see
    # servo/estimators.py) or a plugin's.
    estimator: JacobianEstimatorConfig = dc.field(default_factory=default_jacobian_estimator)
    # Differential IK keeps every joint this far inside its limits, deg; a
    # move that stops short of its command with a joint within
    # joint_limit_check_deg of that bound fails as joint_limit (else
    # target_out_of_reach).
    joint_margin_deg: float = positive(8.0, also=(
        Check(lambda v: v < 45, "must be below 45"),))
    joint_limit_check_deg: float = positive(0.5)
    # The arm's elbow (the IIWA's joint 4, the UR5e's joint 3: the shipped
    # arm's elbow rule, rig/arms.py; a user's arm has none) stays bent by at
    # least this much, deg, on the side of its start: differential IK keeps
    # it there, and a trial's start and goal are drawn again where the arm
    # reaches them only with the elbow bent less than this plus 10 deg (room
    # to probe), nearer the stretched arm's singularity (the elbow at 0),
    # where the arm cannot move outwards and differential IK chatters
    # without moving it.
    elbow_bend_deg: float = 20.0
    # After a zoom command the servo waits for the nominal lens's travel,
    # lengthened by this fraction (a lens whose focal lengths are up to this
    # much longer than nominal travels that much further at the same rate),
    # plus zoom_settle_s, s. Must cover the right lens's focal mismatch.
    zoom_travel_margin: float = at_least(0.1, 0)
    zoom_settle_s: float = at_least(0.05, 0)
    # The first look after a zoom measures k from the target's apparent size
    # in each image; a k this far (as a fraction) from the commanded ratio
    # fails the trial as lens_short_of_command (a lens that did not get there).
    zoom_check_tolerance: float = positive(0.15)
    # The arm has settled when every joint turns slower than this, rad/s,
    # and at least this long after a command, s.
    settle_speed_rad_s: float = positive(0.003)
    min_settle_s: float = positive(0.15)
    # ...and the flange (from the joint angles) is this close to its commanded
    # position, m, or has stopped short of it for settle_wait_s, s.
    settle_position_m: float = positive(1e-5)
    settle_wait_s: float = positive(1.0)
    # Continuous servoing (a law's servo steps that allow it: the
    # uncalibrated law's): the next look is asked for continuous_period_s
    # after each step's command, the arm still moving (no settle, no reach
    # check), the step is taken from where the arm was at the look (its
    # joint sensing, at the capture time) and J is learned from the arm's
    # measured move between looks. false: look and move, the paper's.
    continuous: bool = False
    continuous_period_s: float = positive(0.1)
    # Once the servo has ended (done or failed) the trial goes on this long
    # with the commands held, so that the error is measured with the arm at
    # rest (the paper measured it so, with a teach pendant): the settle
    # check above is instantaneous, and the last look can fall on a zero
    # crossing of the arm's ringing after the final move, s.
    rest_s: float = at_least(0.5, 0)
    # The commanded and measured flange positions may differ by this much
    # once settled, m (else: out of reach).
    reach_tolerance_m: float = positive(0.002)
    # Where the search stage puts the target corner in both images: u = 0,
    # v this far above the principal point (negative: above), px at the
    # initial focal length; and how near is near enough, px.
    search_goal_v_px: float = finite(-60.0)
    search_tolerance_px: float = positive(20.0)
    # Where fixation holds the target corner (v, px; u = 0) and how precisely.
    fixation_goal_v_px: float = finite(-100.0)
    fixation_tolerance_px: float = positive(3.0)
    # Size of the gaze controller's probing turns, rad.
    gaze_probe_rad: float = positive(0.005)
    # False: a passive head, the classic fixed stereo rig: the cameras never
    # turn and the lenses never zoom (final_focal_length_mm must be the
    # initial one); a corner out of view at the start fails the trial.
    active_head: bool = True
    # The supervisor's period, s.
    tick_s: float = positive(0.02)
    # Failure limits: looks without a valid pseudo-image in a row; seconds a
    # look may take; steps without 10 % progress; looks in all; seconds in a stage.
    lost_track_looks: int = integer_at_least(3, 1)
    # Look validation (servo/look_validation.py): each look is checked before
    # it is used against the scene (the target fixed unless the head or lens
    # was commanded), the model's prediction of the last move and the stereo
    # pair's vertical disparity, with thresholds of validation_sigmas times the
    # tracker's sigma (perception.error_model); the model's own error as a
    # fraction of the change it predicts; px of relative vertical disparity a
    # millimetre of arm motion may change, at the initial focal length
    # (growing as the focal length squared). A rejected look is taken again;
    # rejected_looks_limit in a row end the trial (lost_track).
    look_validation: bool = True
    validation_sigmas: float = positive(10.0)
    validation_model_error: float = at_least(0.3, 0, "must be >= 0")
    validation_disparity_px_per_mm: float = at_least(0.1, 0, "must be >= 0")
    rejected_looks_limit: int = integer_at_least(20, 1)
    # A target that jumps further than this without a command (seen twice)
    # means the head moved: the servo searches again. A smaller jump only
    # moves the baseline the checks compare with.
    disturbance_px: float = positive(40.0)
    # Once a rejected look has turned out to be an outlier in a trial, each
    # decision is taken from at least this many looks at one pose, each
    # corner the mean of the looks that agree on it (1: single looks).
    consensus_looks: int = integer_at_least(3, 1)
    look_timeout_s: float = positive(0.5)
    no_progress_steps: int = integer_at_least(6, 1)
    max_looks: int = integer_at_least(150, 1)
    stage_timeout_s: float = positive(30.0)
