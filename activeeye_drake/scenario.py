"""The scenario: every number that defines a simulated experiment, loaded from YAML.

A scenario is a tree of dataclasses read with Drake's ``yaml_load_typed``, so an
unknown key, a missing structure or a wrong type is an error for free. Values
are checked once, when loaded, and any bad one raises :class:`ScenarioError`
with a one-line message that names it: a field's own range or choices are
declared with the field (``positive(0.7)``, ``one_of(...)``: see
``field_checks``), and :func:`validate_scenario` holds the rules that relate
several fields.
"""


import dataclasses as dc
import difflib
import math
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from activeeye_drake.field_checks import (Check, at_least, checked, each_of, field_problems,
                                          is_finite as _finite,
                                          finite, integer_at_least, number_range, numbers,
                                          one_of, positive, positive_integer, within)




# Campaign head modes.
HEADS = ("static", "fixating", "turned", "passive")
# What the trackers see (sensor.fidelity; "kinematic" is the shorthand for
# projected observations on ideal motion).
FIDELITY_LEVELS = ("rendered", "projected", "kinematic")
# How the arm, head and lenses move (the scenario's motion).
MOTIONS = ("dynamic", "ideal")
# Drake's render engines (sensor.renderer).
RENDERERS = ("vtk", "gl")


class ScenarioError(ValueError):
    """A scenario value that cannot be simulated; the message names it."""


@dc.dataclass
class LensConfig:
    """A motorised zoom lens (the same model for both cameras)."""

    # Focal length at the start of a simulation, mm.
    initial_focal_length_mm: float = positive(25.0)
    # The lens's zoom range, mm: a 6x motorised C-mount zoom of the class of
    # the Computar M6Z1212 (12.5-75 mm, f/1.2, for 1/2-inch sensors, with
    # motorised zoom, focus and iris), the kind of lens active heads of the
    # paper's time carried; the figures are that lens's published
    # specification as remembered, not checked against a datasheet here (no
    # network). The paper's 25-45 mm lie inside it.
    min_focal_length_mm: float = positive(12.5)
    max_focal_length_mm: float = positive(75.0)
    # How fast the zoom motor moves the focal length, mm/s.
    zoom_rate_mm_per_s: float = positive(20.0)
    # Period of the lens motor's update, s (0.4 mm a step at 20 mm/s).
    update_period_s: float = positive(0.02)


@dc.dataclass
class SensorConfig:
    """The camera's image sensor (default: 1/2-inch, 640 x 480, 10 um pixels)."""

    width_px: int = positive_integer(640)
    height_px: int = positive_integer(480)
    # Side of one square pixel, mm.
    pixel_pitch_mm: float = positive(0.010)
    # Each pixel integrates light over its area: the renderer point-samples a
    # picture this many times finer on each axis and the sensor averages it
    # down. Full frames serve detection and the disks' apparent sizes, for
    # which point sampling suffices (measured: see README); the windows around
    # tracked corners, where sub-pixel accuracy is needed, use the next factor.
    oversampling: int = positive_integer(1)
    # Windows of the image that a tracker asks for (around the corners it
    # follows) are integrated this many times finer per axis, at a fraction of
    # the cost of oversampling the whole frame.
    window_oversampling: int = positive_integer(6)
    # Along the straight edge a tracked corner's window is placed on, the
    # picture barely changes: along the pixel axis nearest the edge such a
    # window takes this many samples a pixel (more where the edge is tilted
    # from that axis: sensor.window_sampling), window_oversampling across it.
    # Where windows overlap, each pixel is taken from the one finest across
    # the edge nearest it. Equal to window_oversampling: every window fine on
    # both axes; 1 renders the edge windows in about half the time.
    window_along_edge_oversampling: int = positive_integer(6)
    # Time between frames, s: the camera renders once per period (and, when
    # its capture_request input is connected, only if a new look was asked for).
    frame_period_s: float = positive(0.02)
    # What a real camera adds, all off by default (neither method knows of
    # them): radial lens distortion (normalised coordinates, x_d = x (1 + k1
    # r^2 + k2 r^4)), applied as a remap of the rendered image and, at the
    # projected level, to the projected points; a Gaussian point-spread
    # function of this sigma, px; read noise (standard deviation, grey levels)
    # and shot noise (its standard deviation at full scale, 255, growing as
    # the square root of the signal), grey levels. Blur and noise need pixels:
    # the projected level ignores them. Distortion renders whole frames (it
    # moves pixels across the image); blur the tracked rectangles grown by
    # its kernel's reach; noise is drawn for every pixel.
    distortion_k1: float = within(0.0, -1, 1)
    distortion_k2: float = within(0.0, -1, 1)
    blur_sigma_px: float = within(0.0, 0, 50)
    read_noise_grey: float = within(0.0, 0, 50)
    shot_noise_grey: float = within(0.0, 0, 50)
    # What the trackers see. "rendered": cameras render images and the
    # trackers measure them; or "projected": nothing is rendered, each
    # tracker's observation is the true projection of the corners plus
    # perception.error_model (much faster, for large studies). How the arm,
    # head and lenses move is the scenario's own choice (``motion``);
    # "kinematic" is the shorthand for projected observations with
    # ``motion: ideal`` (see activeeye_drake/levels.py).
    fidelity: str = one_of("rendered", FIDELITY_LEVELS)
    # Which of Drake's render engines draws the images: "vtk"
    # (RenderEngineVtk, through EGL) or "gl" (RenderEngineGl, through an X
    # display: where none is set, a virtual one is started, Xvfb through
    # pyvirtualdisplay; see activeeye_drake/display.py). Lights and colours
    # are the same for both.
    renderer: str = one_of("vtk", RENDERERS)
    # Which pixels a frame renders: "tracked" (the rectangles holding the
    # tracked disks, the only pixels the trackers read, the rest left at the
    # background colour; a render costs its pixels) or "full" (every pixel).
    render_region: str = one_of("tracked", ("tracked", "full"))
    # Depth range the renderer draws, m; near clips the camera's own lens.
    near_clip_m: float = positive(0.1)
    far_clip_m: float = positive(10.0)

    @property
    def renders(self) -> bool:
        """Whether cameras render pixels for the trackers (else each
        observation is projected from the truth)."""
        return self.fidelity == "rendered"



@dc.dataclass
class MountingImperfections:
    """How the right camera is mounted differently from the left (the reference).

    These are the small errors of a real head that eq. (1) of the paper is built
    to tolerate.
    """

    # Roll of the right camera about its optical axis, degrees.
    cyclotorsion_deg: float = within(0.0, -10, 10, unit=" deg")
    # Extra downward tilt of the right camera about its image x axis, degrees.
    tilt_difference_deg: float = within(0.0, -10, 10, unit=" deg")
    # Height of the right camera's optical centre above the left's, mm.
    vertical_offset_mm: float = 0.0
    # Fractional error of the right lens's focal length: f_right = (1 + m) f.
    focal_mismatch: float = within(0.0, -0.5, 0.5, open_low=True, open_high=True)


@dc.dataclass
class HeadConfig:
    """The active stereo head: a mount with two pan-tilt units and cameras."""

    # Top centre of the head's mounting bar in the world (robot base) frame, m.
    position_W_m: list[float] = numbers(lambda: [2.75, 0.0, 0.75], 3)
    # Distance between the two pan axes, along world Y, m.
    baseline_m: float = positive(0.94)
    # Both cameras start turned towards this world point, m.
    initial_aim_point_W_m: list[float] = numbers(lambda: [0.75, 0.06, 0.40], 3)
    # PD gains of the pan-tilt motors (position servo in the plant).
    kp_Nm_per_rad: float = 20.0
    kd_Nms_per_rad: float = 1.0
    imperfections: MountingImperfections = dc.field(
        default_factory=MountingImperfections)


@dc.dataclass
class IiwaConfig:
    """The KUKA IIWA 14 and its joint position servo."""

    # Initial (and default commanded) joint angles, degrees.
    q0_deg: list[float] = checked(
        default_factory=lambda: [12.1, 30.19, 4.17, -81.76, 36.31, -27.18, -35.35],
        check=Check(lambda v: len(v) == 7, "", message=lambda key, v: (
            f"{key} has {len(v)} values, the IIWA has 7 joints")))
    # Joint stiffness and damping of the position servo (plant PD, with exact
    # gravity compensation on top).
    kp_Nm_per_rad: list[float] = numbers(
        lambda: [4000.0, 4000.0, 2500.0, 2500.0, 1000.0, 600.0, 400.0], 7, non_negative=True)
    kd_Nms_per_rad: list[float] = numbers(
        lambda: [150.0, 150.0, 80.0, 80.0, 20.0, 10.0, 5.0], 7, non_negative=True)
    # Differential IK's pull towards q0_deg in the null space of the flange's
    # motion, 1/s (the arm is redundant: without it the elbow drifts from
    # trial to trial). Small enough that the pull's joint speeds stay below
    # the settle rule's servo.settle_speed_rad_s.
    joint_centering_gain_per_s: float = at_least(0.01, 0)


@dc.dataclass
class ArmEffectsConfig:
    """What makes the arm inexact (activeeye_drake/arm_effects.py), all off
    by default; sims/paper_lab.yaml sets each to the magnitude named here."""

    # ISO 9283 pose repeatability RP of the flange, mm: each distinct command
    # is reached with this scatter. The KUKA LBR iiwa 14 R820's data sheet
    # gives +/-0.15 mm (the figure as remembered, not checked here: no network).
    repeatability_mm: float = within(0.0, 0.0, 10.0, unit=" mm")
    # Standard deviation of each joint's zero offset between the controller's
    # arm model and the arm (a kinematic calibration error), drawn per trial,
    # deg. Assumed: 0.01 deg, a factory-calibrated arm's order.
    joint_offset_deg: float = within(0.0, 0.0, 5.0, unit=" deg")
    # Each joint's play (lost motion), deg: a reversing joint stops short by
    # it. Assumed: 1 arcmin (0.0167 deg), the order of a harmonic drive's.
    backlash_deg: float = within(0.0, 0.0, 5.0, unit=" deg")

    @property
    def any(self) -> bool:
        return bool(self.repeatability_mm or self.joint_offset_deg or self.backlash_deg)


@dc.dataclass
class DiskConfig:
    """The two 3.5-inch floppy disks (90 x 94 x 3.3 mm, models/*_disk.sdf)."""

    # Radius of the cartridge's rounded corners, mm: the disks' faces are
    # built from it (scene.rounded_disk_text); 0 makes them sharp. The servo
    # and the ground truth use the extrapolated corner, where the straight
    # edges would meet. 2.5 mm is the value the models were drawn with; the
    # cartridge's standard (ECMA-100 / ISO 8860) fixes its outline, but its
    # corner radius is assumed here, not checked against the standard's
    # drawing (no network).
    corner_radius_mm: float = within(2.5, 0.0, 10.0, unit=" mm")


@dc.dataclass
class PoseConfig:
    """A pose in the world frame: translation and roll-pitch-yaw."""

    xyz_m: list[float] = numbers(lambda: [0.0, 0.0, 0.0], 3)
    rpy_deg: list[float] = numbers(lambda: [0.0, 0.0, 0.0], 3)


@dc.dataclass
class DiskErrorModel:
    """How the rendered tracker errs on one disk's corner, for the projected
    fidelity level (sensor.fidelity: projected)."""

    # Mean error (bias) and standard deviation of the tracked corner, (u, v) px.
    bias_px: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    sigma_px: list[float] = dc.field(default_factory=lambda: [0.05, 0.05])
    # Relative standard deviation of the face's apparent size and right-edge height.
    size_sigma_fraction: float = 0.001


def _usable_disk_model(m: DiskErrorModel) -> bool:
    values = [*m.bias_px, *m.sigma_px, m.size_sigma_fraction]
    return (len(m.bias_px) == 2 and len(m.sigma_px) == 2 and all(map(_finite, values))
            and min(*m.sigma_px, m.size_sigma_fraction) >= 0)


def disk_error_model(default_factory) -> DiskErrorModel:
    return checked(default_factory=default_factory, check=Check(
        _usable_disk_model, "needs two biases, two non-negative sigmas (px) and a "
        "non-negative size_sigma_fraction", show=lambda m: str(dc.asdict(m))))


@dc.dataclass
class TrackerErrorModel:
    """The rendered tracker's errors, measured by analysis/benchmarks/tracking_accuracy.py
    (100 random views x 2 cameras, 25-45 mm, errors against the ground-truth
    projection of the corner frames; see README, Perception)."""

    # Target corner: mean u +0.016 v -0.024 px, sigma u 0.072 v 0.038 px;
    # apparent size sigma 0.05 %.
    target: DiskErrorModel = disk_error_model(lambda: DiskErrorModel(
        bias_px=[0.016, -0.024], sigma_px=[0.072, 0.038], size_sigma_fraction=0.0005))
    # Reference corner: mean u -0.003 v -0.003 px, sigma u 0.062 v 0.035 px;
    # apparent size sigma 0.08 %.
    reference: DiskErrorModel = disk_error_model(lambda: DiskErrorModel(
        bias_px=[-0.003, -0.003], sigma_px=[0.062, 0.035], size_sigma_fraction=0.0008))


@dc.dataclass
class PerceptionConfig:
    """Corner tracking and the pseudo-image."""

    # The trackers run this long after each capture, s (less than a frame; a
    # multiple of the physics step, so their updates add no simulator steps).
    tracker_delay_s: float = 0.005
    # How far the finely integrated windows reach along each tracked edge from
    # its corner, px: the tracker fits edge points out to 6 px less (the
    # profiles' half-width and a margin).
    window_half_size_px: int = positive(36)
    # A disk face with less apparent area is refused as too small, px.
    min_area_px: float = positive(400.0)
    # "paper" (eq. 1, a vertical ratio per point) or "common_scale" (one ratio,
    # from the target's right edge seen in both views).
    rsd_method: str = one_of("paper", ("paper", "common_scale"))
    # Eq. (1)'s guard: |v| in the right image at least this, px.
    min_abs_v_px: float = positive(40.0)
    # The tracker's error model, for sensor.fidelity: projected.
    error_model: TrackerErrorModel = dc.field(default_factory=TrackerErrorModel)
    # Tracker faults, off by default: observations delivered this many frame
    # periods late; and this fraction of observations with one corner (drawn
    # at random) displaced by outlier_px in a random direction.
    latency_frames: int = within(0, 0, 20, integer=True)
    outlier_fraction: float = within(0.0, 0, 1)
    outlier_px: float = at_least(5.0, 0, "must be >= 0")
    # A bias on every apparent size the tracker reports, px (an edge that
    # blurs outwards, a threshold): sizes s1 and s2 give k = (s2 + b)/(s1 + b),
    # an error in the zoom factor that neither method knows of.
    size_bias_px: float = within(0.0, -50, 50)


# The Jacobian estimators (servo.estimator), chosen in YAML by tag, e.g.
# ``servo: {estimator: !Rls {forgetting: 0.9}}``. Each starts from the
# probing moves' least-squares J; they differ in how they learn from the
# servo's own steps (``servo.estimators``).


@dc.dataclass
class Broyden:
    """Broyden's rank-one update, guarded (the project's original estimator):
    steps shorter than ``min_step_m`` are not learned from (their image change
    is mostly tracking noise), nor corrections larger than
    ``max_relative_change`` of |J| (an outlier, or a model that no longer
    holds: the servo re-probes when it stops making progress)."""

    min_step_m: float = at_least(0.0015, 0, "must be >= 0")
    max_relative_change: float = positive(0.3, "must be > 0")


@dc.dataclass
class Rls:
    """Recursive least squares with exponential forgetting: every row of J
    shares the regressor (the move), so one 3 x 3 covariance serves all rows;
    older steps weigh ``forgetting`` times less per step. Steps shorter than
    ``min_step_m`` are not learned from."""

    forgetting: float = within(0.9, 0, 1, open_low=True)
    min_step_m: float = at_least(0.0015, 0, "must be >= 0")


@dc.dataclass
class Kalman:
    """A Kalman filter on vec(J) (9 states): J drifts as a random walk whose
    standard deviation per step is ``process_noise_fraction`` of |J|, and
    each step's image change is measured with ``measurement_noise_px``
    standard deviation per component (the tracker's noise, through the
    difference of two looks)."""

    process_noise_fraction: float = positive(0.02, "must be > 0")
    measurement_noise_px: float = positive(0.15, "must be > 0")


@dc.dataclass
class ReprobeOnly:
    """No online update: J is the probes' and is learned afresh (three probing
    moves) whenever the servo stops making progress, up to ``max_reprobes``
    times in a trial."""

    max_reprobes: int = integer_at_least(3, 0)


@dc.dataclass
class Robust:
    """An M-estimator over a window of steps: J fitted by iteratively
    reweighted least squares with Huber's weights to the last ``window``
    steps (the probes first among them), so that one step whose look carried
    an outlier counts only in proportion to ``huber_px`` over its residual
    (px) instead of in full; held towards the previous J where the window's
    steps do not reach. Steps shorter than ``min_step_m`` are not learned
    from."""

    window: int = integer_at_least(8, 3)
    huber_px: float = positive(0.5, "must be > 0")
    min_step_m: float = at_least(0.0015, 0, "must be >= 0")


JacobianEstimatorConfig = typing.Union[Broyden, Rls, Kalman, ReprobeOnly, Robust]


def estimator_name(config: JacobianEstimatorConfig) -> str:
    """What records and pages call an estimator: its YAML tag, and the fields
    set away from their defaults, e.g. ``Rls`` or ``Rls(forgetting=0.8)``."""
    changed = []
    for field in dc.fields(config):
        default = (field.default if field.default is not dc.MISSING
                   else field.default_factory())
        value = getattr(config, field.name)
        if value != default:
            changed.append(f"{field.name}={value!r}")
    return type(config).__name__ + (f"({', '.join(changed)})" if changed else "")


class ControlLaw:
    """The YAML config of a control law (``servo.controller``, each of
    ``campaign.methods``): a dataclass subclass registered with
    :func:`register_control_law` under its class name as tag, e.g.
    ``!Calibrated {condition: after_zoom}``. A law is one module (its config,
    its Controller): the scenario knows none by name."""

    # What the law can do, which commands, campaigns and pages ask it (never
    # its name). It runs with a fixed head (servo.active_head: false):
    fixed_head: typing.ClassVar[bool] = False
    # It learns J with servo.estimator (campaign.estimators vary it):
    learns_jacobian: typing.ClassVar[bool] = False
    # It zooms to servo.final_focal_length_mm (a law that does not is run at
    # the lens's initial focal length only):
    zooms: typing.ClassVar[bool] = False
    # It fixates the target when servo.fixate asks (a campaign's fixating head):
    fixates: typing.ClassVar[bool] = False
    # What a study page says the law is (Markdown, one paragraph), and what
    # its configurations mean where it has several (empty: nothing more).
    description: typing.ClassVar[str] = ""
    variants_note: typing.ClassVar[str] = ""

    def method_name(self) -> str:
        """What campaign keys, records, statistics and reports call this law
        in this configuration (formatted for people, never parsed)."""
        raise NotImplementedError

    @property
    def calibrated_before_zoom(self) -> bool:
        """It zooms keeping a calibration made at the initial focal length
        (its image measurements then at the wrong scale)."""
        return False

    @classmethod
    def variants(cls) -> list["ControlLaw"]:
        """Every configuration a report lists, in reading order."""
        return [cls()]

    def make_controller(self, servo: "ServoConfig", head) -> typing.Any:
        """The law's Controller for ``servo`` and the head's specification
        (``servo.protocol.HeadFacts``)."""
        raise NotImplementedError


# The registered laws, the default (the paper's method) first.
_CONTROL_LAWS: list[type] = []
DEFAULT_CONTROL_LAW = "Uncalibrated"


def register_control_law(cls: type) -> type:
    """Makes a ControlLaw dataclass a tag of ``servo.controller`` and of
    ``campaign.methods`` (a class decorator). The registry is data: the
    schema reads it when a scenario is loaded or written (``law_schema``)."""
    if not (isinstance(cls, type) and issubclass(cls, ControlLaw) and dc.is_dataclass(cls)):
        raise TypeError(f"{cls!r} is not a ControlLaw dataclass")
    # Drake's loader reads a field's type from the dataclass field: resolve
    # the annotations a module with ``from __future__ import annotations``
    # leaves as strings.
    for name, schema in typing.get_type_hints(cls).items():
        if name in cls.__dataclass_fields__:
            cls.__dataclass_fields__[name].type = schema
    names = [law.__name__ for law in _CONTROL_LAWS]
    if cls.__name__ in names:
        existing = _CONTROL_LAWS[names.index(cls.__name__)]
        if (existing.__module__, existing.__qualname__) != (cls.__module__, cls.__qualname__):
            # One tag, one law: a second module's law of the same name would
            # silently take the first one's place in every scenario.
            raise ScenarioError(f"the tag !{cls.__name__} is registered twice, by "
                                f"{existing.__module__} and by {cls.__module__}")
        _CONTROL_LAWS[names.index(cls.__name__)] = cls
    else:
        _CONTROL_LAWS.append(cls)
    _CONTROL_LAWS.sort(key=lambda law: law.__name__ != DEFAULT_CONTROL_LAW)
    return cls


def schema_type(declared):
    """The type the YAML schema reads for a declared field type: a field of
    ``ControlLaw`` (or a list of them) takes any registered law, by its tag
    (the Union of the registry as it is now); any other type as declared."""
    union = typing.Union[tuple(_CONTROL_LAWS)] if _CONTROL_LAWS else ControlLaw
    if declared is ControlLaw:
        return union
    if typing.get_origin(declared) is list and typing.get_args(declared) == (ControlLaw,):
        return list[union]
    return declared


def law_schema() -> type:
    """The Scenario schema with its law fields reading the registry: Drake's
    YAML reads and writes a dataclass field's type, so the fields declared
    ``ControlLaw`` are given the registered laws' Union before a scenario is
    read or written. Returns Scenario."""
    for holder in (ServoConfig, CampaignConfig):
        for field in dc.fields(holder):
            declared = holder.__annotations__.get(field.name)
            if schema_type(declared) is not declared:
                field.type = schema_type(declared)
    return Scenario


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


def control_laws() -> list[type]:
    """The registered control laws: the built-in ones (``activeeye_drake.servo``
    registers them, imported with the package) and any a plugin registered."""
    return list(_CONTROL_LAWS)


def method_names() -> list[str]:
    """Every registered law's method names, in reading order."""
    return [v.method_name() for law in control_laws() for v in law.variants()]


def default_control_law() -> ControlLaw:
    return _CONTROL_LAWS[0]()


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
    # How J is learned from the servo's own steps (see Broyden, Rls, Kalman,
    # ReprobeOnly above).
    estimator: JacobianEstimatorConfig = dc.field(default_factory=Broyden)
    # Differential IK keeps every joint this far inside its limits, deg; a
    # move that stops short of its command with a joint within
    # joint_limit_check_deg of that bound fails as joint_limit (else
    # target_out_of_reach).
    joint_margin_deg: float = positive(8.0, also=(
        Check(lambda v: v < 45, "must be below 45"),))
    joint_limit_check_deg: float = positive(0.5)
    # The elbow (joint 4) stays bent by at least this much, deg, on the side
    # of iiwa.q0_deg: differential IK keeps it there, and a trial's start and
    # goal are drawn again where the arm reaches them only with the elbow
    # bent less than this plus 10 deg (room to probe), nearer the stretched
    # arm's singularity (joint 4 at 0), where the arm cannot move outwards
    # and differential IK chatters without moving it.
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
    # limits, simulated from one event to the next: activeeye_drake/kinematic.py).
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
    iiwa: IiwaConfig = dc.field(default_factory=IiwaConfig)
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


def load_scenario(filename: "str | Path | None" = None, scenario_text: str = "{}",
                  *more_texts: str) -> Scenario:
    """Reads a scenario from a YAML file (or the defaults), then applies
    ``scenario_text`` and any ``more_texts`` (YAML) on top of it in turn, and
    validates the result.

    Raises ScenarioError with a one-line message on a missing file, a YAML
    syntax error (with its line and column), an unknown key, a value of the
    wrong type (naming its key and the type expected) or a value out of range.
    """
    law_schema()
    scenario = Scenario()
    if filename is not None:
        if not str(filename).strip():
            raise ScenarioError("the scenario file's name is empty")
        path = Path(filename)
        if path.is_dir():
            raise ScenarioError(f"{path} is a directory, not a scenario file")
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {path}")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(f"scenario file {path} cannot be read: {e}") from None
        if _is_empty_yaml(text):
            raise ScenarioError(f"scenario file {path} is empty (a scenario is a mapping of "
                                "keys; sims/default.yaml is an example)")
        scenario = _load(text, scenario, str(path))
    for text in (scenario_text, *more_texts):
        scenario = _load(text, scenario, "scenario text")
    validate_scenario(scenario)
    return scenario


class TagsAsKeys(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Reads Drake's tagged variants (``!Rls {forgetting: 0.9}``) as mappings
    with a ``_tag`` entry (``"!Rls"``): a scenario as plain data, to check and
    compare key by key (with libyaml's parser where PyYAML has it)."""


class DuplicateKey(yaml.YAMLError):
    """A mapping that names one key twice (YAML would silently keep the last)."""

    def __init__(self, key, first: tuple[int, int], second: tuple[int, int]):
        where = (f"line {first[0]}, columns {first[1]} and {second[1]}" if first[0] == second[0]
                 else f"lines {first[0]} and {second[0]}")
        super().__init__(f"key {key!r} appears twice, at {where}; keep one")


def _construct_mapping_once(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            key = key_node.value
            line = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            if key in seen:
                raise DuplicateKey(key, seen[key], line)
            seen[key] = line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


TagsAsKeys.construct_mapping = _construct_mapping_once


def _is_empty_yaml(text: str) -> bool:
    try:
        return yaml.load(text, Loader=TagsAsKeys) is None
    except yaml.YAMLError:
        return False


def _tagged(loader, tag, node):
    value = (loader.construct_mapping(node, deep=True)
             if isinstance(node, yaml.MappingNode) else {})
    return {"_tag": f"!{tag}", **value}


TagsAsKeys.add_multi_constructor("!", _tagged)


def _load(text: str, defaults: Scenario, where: str) -> Scenario:
    try:
        data = yaml.load(text, Loader=TagsAsKeys)
    except DuplicateKey as e:
        raise ScenarioError(f"{where}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).strip().splitlines()[0]
        raise ScenarioError(f"{where}: YAML syntax error{at}: {problem}") from None
    if data is not None and not isinstance(data, dict):
        raise ScenarioError(f"{where}: a scenario is a mapping of keys, not {data!r}")
    if data is None:
        return defaults     # empty text, or comments only: nothing to apply
    sensor = data.get("sensor")
    fidelity = (sensor.get("fidelity", defaults.sensor.fidelity) if isinstance(sensor, dict)
                else defaults.sensor.fidelity)
    if fidelity == "kinematic" and data.get("motion") == "dynamic":
        # (A scenario dumped from a kinematic one says motion: ideal.)
        raise ScenarioError(f"{where}: motion = 'dynamic' contradicts sensor.fidelity = "
                            "'kinematic' (projected observations on ideal motion): for the "
                            "plant's dynamics write sensor.fidelity: projected")
    problem = _type_problem(data, Scenario, "")
    if problem is not None:
        raise ScenarioError(f"{where}: {problem}")
    try:
        scenario = yaml_load_typed(schema=Scenario, defaults=defaults, data=text)
    except (RuntimeError, ValueError, TypeError, yaml.YAMLError) as e:
        first_line = str(e).strip().splitlines()[0] if str(e).strip() else repr(e)
        raise ScenarioError(f"{where}: {first_line}") from None
    if isinstance(sensor, dict) and sensor.get("fidelity") == "kinematic":
        # The shorthand: projected observations on ideal motion.
        scenario.motion = "ideal"
    elif (defaults.sensor.fidelity == "kinematic" and scenario.sensor.fidelity != "kinematic"
          and "motion" not in data):
        # Leaving the shorthand leaves what it implied.
        scenario.motion = "dynamic"
    return scenario


def _type_problem(value, schema, key: str) -> str | None:
    """What is wrong with the type of a YAML value for ``schema`` (the
    dataclass field's type), naming its dotted ``key``, or an unknown key or
    tag; None if nothing is."""
    shown = f"{key} = {value!r}"
    # Drake's bound C++ configs (MultibodyPlantConfig) list their fields too.
    fields = getattr(schema, "__fields__", None)
    if dc.is_dataclass(schema) or fields is not None:
        if not isinstance(value, dict):
            return f"{shown} must be a mapping (the fields of {schema.__name__})"
        hints = ({name: schema_type(t) for name, t in typing.get_type_hints(schema).items()}
                 if dc.is_dataclass(schema) else {f.name: f.type for f in fields})
        for name, item in value.items():
            where = f"{key}.{name}" if key else str(name)
            if name == "_tag":
                continue
            if name not in hints and key == "servo" and name in MOVED_SERVO_KEYS:
                tags = MOVED_SERVO_KEYS[name]
                return (f"{where} is now a knob of the law that reads it: give it as "
                        f"servo: {{controller: !{tags[0]} {{{name}: ...}}}} (and in each "
                        f"campaign.methods entry of {' or '.join('!' + t for t in tags)})")
            if name not in hints:
                close = difflib.get_close_matches(str(name), list(hints), n=1)
                known = (f"did you mean {close[0]}?" if close
                         else f"its keys: {', '.join(hints)}" if len(hints) <= 12
                         else "sims/default.yaml lists every key")
                return f"{where} is not a key of {key or 'the scenario'} ({known})"
            problem = _type_problem(item, hints[name], where)
            if problem is not None:
                return problem
        return None
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin is typing.Union:
        variants = {f"!{a.__name__}": a for a in args}
        if not isinstance(value, dict):
            return f"{shown} must be one of {', '.join(f'{t} {{...}}' for t in variants)}"
        # Untagged, it is the first variant (as Drake reads and writes it).
        variant = variants.get(value["_tag"]) if "_tag" in value else args[0]
        if variant is None:
            return (f"{key} = {value['_tag']} is not a known tag "
                    f"(one of {', '.join(variants)})")
        return _type_problem(value, variant, key)
    if origin is list:
        if not isinstance(value, list):
            return f"{shown} must be a list of {_type_name(args[0])}"
        for i, item in enumerate(value):
            problem = _type_problem(item, args[0], f"{key}[{i}]")
            if problem is not None:
                return problem
        return None
    if origin is dict:
        if not isinstance(value, dict):
            return f"{shown} must be a mapping of {_type_name(args[0])} to {_type_name(args[1])}"
        for name, item in value.items():
            problem = _type_problem(item, args[1], f"{key}.{name}")
            if problem is not None:
                return problem
        return None
    if schema is float and not (_is_number(value) or _parses(value, float)):
        return f"{shown} must be a number (float)"
    if schema is int and not (_is_integer(value) or _parses(value, int)):
        return f"{shown} must be an integer"
    if schema is bool and not isinstance(value, bool):
        return f"{shown} must be true or false"
    if schema is str and not isinstance(value, str):
        return f"{shown} must be a string"
    return None


def _type_name(schema) -> str:
    if typing.get_origin(schema) is typing.Union:
        return "tagged values"
    return {float: "numbers", int: "integers", bool: "booleans", str: "strings"}.get(
        schema, getattr(schema, "__name__", str(schema)))


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_integer(value) -> bool:
    return _is_number(value) and float(value).is_integer()


def _parses(value, kind) -> bool:
    """Drake's loader reads a quoted number for a number field."""
    if not isinstance(value, str):
        return False
    try:
        kind(value)
    except ValueError:
        return False
    return True


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ScenarioError(message)


def _parse_key(key: str) -> list:
    """``a.b[2].c`` -> ``["a", "b", 2, "c"]``."""
    parts = []
    for name in key.split("."):
        index = None
        if name.endswith("]") and "[" in name:
            name, _, rest = name.partition("[")
            index = rest[:-1]
            if not index.isdigit():
                raise ScenarioError(f"campaign.sweep.parameter {key!r}: [{index}] is not an index")
        if not name.isidentifier():
            raise ScenarioError(f"campaign.sweep.parameter {key!r}: {name!r} is not a key")
        parts.append(name)
        if index is not None:
            parts.append(int(index))
    return parts


def _get(holder, part):
    return holder[part] if isinstance(part, int) else getattr(holder, part)


def _number_slot(scenario: "Scenario", key: str) -> tuple:
    """(holder, last part, current value) of the number a dotted key names."""
    parts = _parse_key(key)
    holder, value = None, scenario
    for part in parts:
        try:
            holder, value = value, _get(value, part)
        except (AttributeError, IndexError, TypeError):
            raise ScenarioError(f"campaign.sweep.parameter {key!r}: the scenario has no "
                                f"{part!r} there") from None
    last = parts[-1]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"campaign.sweep.parameter {key!r} is not a number "
                            f"(it is {value!r})")
    return holder, last, value


def scenario_number(scenario: "Scenario", key: str) -> float:
    """The number a dotted key (with ``[i]`` for list elements) names."""
    return float(_number_slot(scenario, key)[2])


def set_scenario_number(scenario: "Scenario", key: str, value: float) -> None:
    """Sets the number a dotted key names (an int key keeps int values)."""
    holder, last, current = _number_slot(scenario, key)
    if isinstance(current, int):
        if float(value) != int(value):
            raise ScenarioError(f"campaign.sweep: {key} is an integer, not {value}")
        value = int(value)
    if isinstance(last, int):
        holder[last] = value
    else:
        setattr(holder, last, value)


def validate_scenario(s: Scenario) -> None:
    """Raises ScenarioError naming the first value that cannot be simulated:
    first any value that breaks its own field's rule (declared with the
    field, ``field_checks``), then the rules that relate several fields.

    Joint-limit checks need the model and happen where the plant is built
    (see ``diagram.build_rig``).
    """
    for problem in field_problems(s):
        raise ScenarioError(problem)
    lens = s.lens
    _require(lens.min_focal_length_mm <= lens.initial_focal_length_mm
             <= lens.max_focal_length_mm,
             f"lens.initial_focal_length_mm = {lens.initial_focal_length_mm} is "
             f"outside the zoom range [{lens.min_focal_length_mm}, "
             f"{lens.max_focal_length_mm}] mm")
    sensor = s.sensor
    _require(sensor.near_clip_m < sensor.far_clip_m,
             f"sensor.near_clip_m = {sensor.near_clip_m} must be less than "
             f"sensor.far_clip_m = {sensor.far_clip_m}")
    _require(s.plant_config.time_step > 0,
             f"plant_config.time_step = {s.plant_config.time_step} must be > 0 "
             "(the rig needs a discrete plant)")
    perception = s.perception
    _require(_finite(perception.tracker_delay_s)
             and 0 < perception.tracker_delay_s < sensor.frame_period_s,
             f"perception.tracker_delay_s = {perception.tracker_delay_s} must lie between 0 "
             f"and sensor.frame_period_s = {sensor.frame_period_s}")
    late_s = perception.latency_frames * s.sensor.frame_period_s + perception.tracker_delay_s
    _require(late_s < s.servo.look_timeout_s,
             f"perception.latency_frames = {perception.latency_frames} delivers a look "
             f"{late_s:g} s late, past servo.look_timeout_s = {s.servo.look_timeout_s}")
    servo = s.servo
    _require(s.lens.min_focal_length_mm <= servo.final_focal_length_mm
             <= s.lens.max_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} is outside the "
             f"zoom range [{s.lens.min_focal_length_mm}, {s.lens.max_focal_length_mm}] mm")
    _require(servo.final_focal_length_mm >= s.lens.initial_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} is below "
             f"lens.initial_focal_length_mm = {s.lens.initial_focal_length_mm}: the servo "
             "zooms in, never out")
    _require(_finite(servo.elbow_bend_deg) and 0 <= servo.elbow_bend_deg
             and s.iiwa.q0_deg[3] <= -servo.elbow_bend_deg,
             f"servo.elbow_bend_deg = {servo.elbow_bend_deg} must be a number >= 0 that "
             f"iiwa.q0_deg's elbow ({s.iiwa.q0_deg[3]} deg) bends beyond, to the negative side")
    law = servo.controller
    _require(law.zooms or servo.final_focal_length_mm == s.lens.initial_focal_length_mm,
             f"servo.final_focal_length_mm = {servo.final_focal_length_mm} (--focal) asks "
             f"{law.method_name()} to zoom from lens.initial_focal_length_mm = "
             f"{s.lens.initial_focal_length_mm}, and that law does not zoom")
    _require(law.fixates or not servo.fixate,
             f"servo.fixate (--fixate) asks {law.method_name()} to fixate the target, and "
             "that law does not")
    _require(servo.active_head or (
        servo.controller.fixed_head and not servo.fixate
        and servo.final_focal_length_mm == s.lens.initial_focal_length_mm),
        f"servo.active_head = false (a fixed head) needs a law that runs it (the "
        f"uncalibrated one; not {servo.controller.method_name()}), no "
        f"fixation and servo.final_focal_length_mm = lens.initial_focal_length_mm "
        f"({servo.final_focal_length_mm} vs {s.lens.initial_focal_length_mm})")
    campaign = s.campaign
    sweep = campaign.sweep
    if sweep.parameter:
        _require(bool(sweep.values), f"campaign.sweep.parameter = {sweep.parameter!r} "
                 "has no values")
        scenario_number(s, sweep.parameter)
        _require(all(_finite(v) for v in sweep.values),
                 f"campaign.sweep.values = {sweep.values} must be finite numbers")
    else:
        _require(not sweep.values, f"campaign.sweep.values = {sweep.values} needs a parameter")
    tags = [type(law).__name__ for law in campaign.methods]
    for tag, count in campaign.trials_per_law.items():
        _require(tag in tags, f"campaign.trials_per_law names {tag!r}, not a law of "
                 f"campaign.methods ({', '.join(dict.fromkeys(tags))})")
        _require(isinstance(count, int) and count >= 1,
                 f"campaign.trials_per_law.{tag} = {count} must be a whole number >= 1")
    for focal in campaign.focal_lengths_mm:
        _require(_finite(focal) and s.lens.min_focal_length_mm <= focal
                 <= s.lens.max_focal_length_mm,
                 f"campaign.focal_lengths_mm has {focal}, outside the zoom range")
    mismatch = abs(s.head.imperfections.focal_mismatch) + abs(
        s.trial.randomization.focal_mismatch)
    _require(s.servo.zoom_travel_margin >= mismatch,
             f"servo.zoom_travel_margin = {s.servo.zoom_travel_margin} must cover the right "
             f"lens's focal mismatch ({mismatch:g}: head.imperfections.focal_mismatch plus "
             "trial.randomization.focal_mismatch), or a zoom is looked at before it ends")


