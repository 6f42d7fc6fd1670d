"""The rules a scenario's values must keep: each field's own (declared with
it), then those that relate several fields."""

import typing

from activeeye_drake.field_checks import field_problems, is_finite as _finite
from activeeye_drake.scenario.errors import ScenarioError, require
from activeeye_drake.scenario.numbers import scenario_number
from activeeye_drake.scenario.target_motion import MAX_TARGET_TRAVEL_M

if typing.TYPE_CHECKING:
    from activeeye_drake.scenario.experiment import Scenario


def validate_scenario(s: "Scenario") -> None:
    """Raises ScenarioError naming the first value that cannot be simulated:
    first any value that breaks its own field's rule (declared with the
    field, ``field_checks``), then the rules that relate several fields.

    What needs the arm's model (its joint count, limits and frames, its
    start) is checked where the model is read (``rig.arms.arm_model``),
    before any trial runs.
    """
    for problem in field_problems(s):
        raise ScenarioError(problem)
    lens = s.lens
    require(lens.min_focal_length_mm <= lens.initial_focal_length_mm
             <= lens.max_focal_length_mm,
             f"lens.initial_focal_length_mm = {lens.initial_focal_length_mm} is "
             f"outside the zoom range [{lens.min_focal_length_mm}, "
             f"{lens.max_focal_length_mm}] mm")
    sensor = s.sensor
    require(sensor.near_clip_m < sensor.far_clip_m,
             f"sensor.near_clip_m = {sensor.near_clip_m} must be less than "
             f"sensor.far_clip_m = {sensor.far_clip_m}")
    require(s.plant_config.time_step > 0,
             f"plant_config.time_step = {s.plant_config.time_step} must be > 0 "
             "(the rig needs a discrete plant)")
    perception = s.perception
    require(_finite(perception.tracker_delay_s)
             and 0 < perception.tracker_delay_s < sensor.frame_period_s,
             f"perception.tracker_delay_s = {perception.tracker_delay_s} must lie between 0 "
             f"and sensor.frame_period_s = {sensor.frame_period_s}")
    late_s = perception.latency_frames * s.sensor.frame_period_s + perception.tracker_delay_s
    require(late_s < s.servo.look_timeout_s,
             f"perception.latency_frames = {perception.latency_frames} delivers a look "
             f"{late_s:g} s late, past servo.look_timeout_s = {s.servo.look_timeout_s}")
    servo = s.servo
    require(s.lens.min_focal_length_mm <= servo.final_focal_length_mm
             <= s.lens.max_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} is outside the "
             f"zoom range [{s.lens.min_focal_length_mm}, {s.lens.max_focal_length_mm}] mm")
    require(servo.final_focal_length_mm >= s.lens.initial_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} is below "
             f"lens.initial_focal_length_mm = {s.lens.initial_focal_length_mm}: the servo "
             "zooms in, never out")
    # (That the arm's start bends its elbow beyond it is the arm model's to
    # check: rig.arms.check_arm_start.)
    require(_finite(servo.elbow_bend_deg) and 0 <= servo.elbow_bend_deg,
             f"servo.elbow_bend_deg = {servo.elbow_bend_deg} must be a number >= 0")
    law = servo.controller
    require(law.zooms or servo.final_focal_length_mm == s.lens.initial_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} (--focal) asks "
             f"{law.method_name()} to zoom from lens.initial_focal_length_mm = "
             f"{s.lens.initial_focal_length_mm}, and that law does not zoom")
    require(law.fixates or not servo.fixate,
             f"servo.fixate (--fixate) asks {law.method_name()} to fixate the target, and "
             "that law does not")
    require(servo.active_head or (
        servo.controller.fixed_head and not servo.fixate
        and servo.final_focal_length_mm == s.lens.initial_focal_length_mm),
        f"servo.active_head = false (a fixed head) needs a law that runs it (the "
        f"uncalibrated one; not {servo.controller.method_name()}), no "
        f"fixation and servo.final_focal_length_mm = lens.initial_focal_length_mm "
        f"({servo.final_focal_length_mm} vs {s.lens.initial_focal_length_mm})")
    motion, max_s = s.target_motion, s.trial.max_sim_time_s
    require(motion.travel_m(max_s) <= MAX_TARGET_TRAVEL_M,
            f"target_motion = !{type(motion).__name__} ({motion.describe()}) takes the target "
            f"{motion.travel_m(max_s):.3g} m from its pose by trial.max_sim_time_s = {max_s:g} s, "
            f"beyond the {MAX_TARGET_TRAVEL_M:g} m the arm reaches round it; shorten the "
            "trial or slow the target")
    require(not s.trial.pursuit_s or law.pursues,
            f"trial.pursuit_s = {s.trial.pursuit_s:g} asks {law.method_name()} to pursue the "
            "target, and that law does not")
    campaign = s.campaign
    sweep = campaign.sweep
    if sweep.parameter:
        require(bool(sweep.values), f"campaign.sweep.parameter = {sweep.parameter!r} "
                 "has no values")
        scenario_number(s, sweep.parameter)
        require(all(_finite(v) for v in sweep.values),
                 f"campaign.sweep.values = {sweep.values} must be finite numbers")
    else:
        require(not sweep.values, f"campaign.sweep.values = {sweep.values} needs a parameter")
    repeated = repeated_grid_entry(campaign)
    require(repeated is None, f"{repeated}: a campaign's grid is a set; give each entry once")
    tags = [type(law).__name__ for law in campaign.methods]
    for tag, count in campaign.trials_per_law.items():
        require(tag in tags, f"campaign.trials_per_law names {tag!r}, not a law of "
                 f"campaign.methods ({', '.join(dict.fromkeys(tags))})")
        require(isinstance(count, int) and count >= 1,
                 f"campaign.trials_per_law.{tag} = {count} must be a whole number >= 1")
    for focal in campaign.focal_lengths_mm:
        require(_finite(focal) and s.lens.min_focal_length_mm <= focal
                 <= s.lens.max_focal_length_mm,
                 f"campaign.focal_lengths_mm has {focal}, outside the zoom range")
    mismatch = abs(s.head.imperfections.focal_mismatch) + abs(
        s.trial.randomization.focal_mismatch)
    require(s.servo.zoom_travel_margin >= mismatch,
             f"servo.zoom_travel_margin = {s.servo.zoom_travel_margin} must cover the right "
             f"lens's focal mismatch ({mismatch:g}: head.imperfections.focal_mismatch plus "
             "trial.randomization.focal_mismatch), or a zoom is looked at before it ends")


def repeated_grid_entry(campaign) -> str | None:
    """The first entry a campaign's grid names twice (the same law as its
    records name it, the same estimator configuration, head, focal length or
    swept value), said as ``campaign.heads names 'static' twice``; None if
    every entry is there once."""
    lists = (("campaign.methods", [law.method_name() for law in campaign.methods]),
             ("campaign.estimators", [e.label() for e in campaign.estimators]),
             ("campaign.heads", list(campaign.heads)),
             ("campaign.focal_lengths_mm", [float(f) for f in campaign.focal_lengths_mm]),
             ("campaign.sweep.values", [float(v) for v in campaign.sweep.values]))
    for key, entries in lists:
        seen = set()
        for entry in entries:
            if entry in seen:
                shown = f"{entry:g}" if isinstance(entry, float) else repr(entry)
                return f"{key} names {shown} twice"
            seen.add(entry)
    return None
