"""The rig's sections of a scenario: the lens, the sensor (and its render
engine), the head and its imperfections, the arm, the arm's inexactness, the
disks; and what the trackers report (perception, its error models)."""

import dataclasses as dc

from activeeye_drake.field_checks import (Check, at_least, checked, is_finite as _finite,
                                          numbers, one_of, positive, positive_integer,
                                          registered_name, within)
from activeeye_drake.registry import render_engine_names

# What the trackers see (sensor.fidelity; "kinematic" is the shorthand for
# projected observations on ideal motion).
FIDELITY_LEVELS = ("rendered", "projected", "kinematic")
# The shorthand, decoded here alone: sensor.fidelity -> (what the trackers
# see, the motion it implies).
SHORTHAND_FIDELITY = {"kinematic": ("projected", "ideal")}


def expand_fidelity(fidelity: str, motion: str) -> tuple[str, str]:
    """(what the trackers see, how the rig moves) for a scenario's
    ``sensor.fidelity`` and ``motion``: the shorthand's pair, or the two as given."""
    return SHORTHAND_FIDELITY.get(fidelity, (fidelity, motion))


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
    # Width of one pixel (its side, when square), mm.
    pixel_pitch_mm: float = positive(0.010)
    # Height of one pixel, mm; null: square, pixel_pitch_mm. A camera of the
    # paper's time digitised its 4:3 CCD into the frame grabber's grid, so a
    # 1/2-inch sensor (6.4 x 4.8 mm) read as 512 x 512 pixels had pixels
    # 12.5 um wide and 9.375 um tall (the paper's eq. 3 keeps alpha_u and
    # alpha_v apart). The renderer, the projected observations and the
    # one-pixel bound (referee.paper.one_pixel_error_mm) all take it.
    pixel_height_mm: float | None = checked(None, check=Check(
        lambda v: v is None or (_finite(v) and v > 0),
        "must be a positive number, or null for square pixels"))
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
    # ``motion: ideal`` (see activeeye_drake/fidelity/levels.py).
    fidelity: str = one_of("rendered", FIDELITY_LEVELS)
    # Which of Drake's render engines draws the images: "vtk"
    # (RenderEngineVtk, through EGL) or "gl" (RenderEngineGl, through an X
    # display: where none is set, a virtual one is started, Xvfb; see
    # activeeye_drake/rig/display.py). Lights and colours
    # are the same for both.
    renderer: str = registered_name("vtk", render_engine_names)
    # Which pixels a frame renders: "tracked" (the rectangles holding the
    # tracked disks, the only pixels the trackers read, the rest left at the
    # background colour; a render costs its pixels) or "full" (every pixel).
    render_region: str = one_of("tracked", ("tracked", "full"))
    # Depth range the renderer draws, m; near clips the camera's own lens.
    near_clip_m: float = positive(0.1)
    far_clip_m: float = positive(10.0)

    def pixel_size_mm(self) -> tuple[float, float]:
        """(width, height) of one pixel, mm."""
        height = self.pixel_pitch_mm if self.pixel_height_mm is None else self.pixel_height_mm
        return self.pixel_pitch_mm, height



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
class ArmEffectsConfig:
    """What makes the arm inexact (activeeye_drake/rig/arm_effects.py), all off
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
    # The paper's named cause of its vertical error: the final move, which
    # removes the approach offset blind, stops short of it (> 0: the
    # reference ends above its goal) or runs long (< 0) by this fraction of
    # servo.approach_offset_m. Assumed 0 (the paper gives no magnitude).
    offset_removal_error: float = within(0.0, -1.0, 1.0)

    @property
    def any(self) -> bool:
        return bool(self.repeatability_mm or self.joint_offset_deg or self.backlash_deg
                    or self.offset_removal_error)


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


def _optional_numbers(requirement: str, non_negative: bool = False):
    """An optional list of numbers (null: the arm's own), each finite (and
    >= 0 with ``non_negative``); its length is the arm model's to check."""
    return checked(None, check=Check(
        lambda v: v is None or all(_finite(x) and (x >= 0 or not non_negative) for x in v),
        requirement, show=lambda v: str(v)))


@dc.dataclass
class ArmConfig:
    """The arm that holds the reference disk, and its joints' position servo
    (activeeye_drake/rig/arms.py resolves it). Every value but the model is
    optional: a shipped arm carries its own, a user's file gets those said
    with each field."""

    # A shipped arm (iiwa14: the KUKA LBR iiwa 14 R820; ur5e: the Universal
    # Robots UR5e), or an SDFormat (.sdf) or URDF (.urdf) file of one's own:
    # a path (relative to the working directory) or a package:// URL. Its
    # meshes' relative paths resolve beside the file.
    model: str = checked("iiwa14", check=Check(
        lambda v: isinstance(v, str) and v.strip() != "",
        "must name a shipped arm (iiwa14, ur5e) or a model file", show=repr))
    # Package name -> folder, for the package:// URLs a user's model (or
    # arm.model itself) names (Drake's PackageMap).
    packages: dict[str, str] = dc.field(default_factory=dict)
    # Where the arm's base stands in the world; null: the shipped arm's own
    # place (a user's file: the world origin, where the IIWA stands).
    base_pose: PoseConfig | None = None
    # The frame the reference disk's holder is welded to (its z axis out of
    # the flange, as the IIWA's and the UR5e's); null: the shipped arm's
    # flange (a user's file: the body frame of its chain's last link, a tool
    # link welded on included).
    flange_frame: str | None = None
    # Start (and nominal) joint angles, degrees, one per joint; null: the
    # shipped arm's (the IIWA's holds the reference disk facing the head,
    # its corner 60 mm right of and above the target's), or else solved by
    # inverse kinematics so that the flange starts where the IIWA's start
    # puts it, in position and orientation.
    q0_deg: list[float] | None = _optional_numbers("must be a list of finite angles, deg")
    # Joint stiffness and damping of the position servo (plant PD, with
    # exact gravity compensation on top), one per joint; null: the shipped
    # arm's, or scaled from the joints' effort limits as the IIWA's are
    # (rig/arms.py: KP_PER_EFFORT_PER_RAD, KD_PER_KP_S), or, for a model
    # without effort limits, one gain for all joints (DEFAULT_KP).
    kp_Nm_per_rad: list[float] | None = _optional_numbers(
        "must be a list of non-negative numbers, Nm/rad", non_negative=True)
    kd_Nms_per_rad: list[float] | None = _optional_numbers(
        "must be a list of non-negative numbers, Nms/rad", non_negative=True)
    # Differential IK's pull towards q0_deg in the null space of the
    # flange's motion, 1/s, for a redundant arm (more than six joints; none
    # is set for a six-joint arm, which has no null space). Small enough that
    # the pull's joint speeds stay below the settle rule's
    # servo.settle_speed_rad_s.
    joint_centering_gain_per_s: float = at_least(0.01, 0)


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
