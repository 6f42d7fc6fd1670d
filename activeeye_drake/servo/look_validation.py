"""Look validation: a look is used only when it agrees with what the scene
and the servo's own commands allow (plain Python, no Drake types).

Every threshold is in units of the tracker's own error, the standard
deviations of ``perception.error_model`` (per corner and image axis), times
``servo.validation_sigmas``. A difference of two looks has sqrt(2) times a
look's sigma. Three checks:

* ``target_moved``: the target is fixed in the world. With no head or lens
  command since the last accepted look, each camera's target corner stays
  within ``n sqrt(2) sigma`` (per axis) of where that look had it. A move of
  the arm does not move it.
* ``off_prediction``: once the controller has a model of its last move, the
  pseudo-image is where the model predicted (``u_prev - J dF``), within
  ``n sqrt(2) sigma_u`` (the tracker's sigma carried through eq. (1) at this
  look's corners) plus ``servo.validation_model_error`` times the size of the
  predicted change (the model's own error, in any component: the rows share
  the move).
* ``stereo_disagreement``: the reference corner's vertical disparity
  (``v_left - v_right``) less the target's changes only as much as the arm's
  move can change it: ``n sqrt(2) sigma_D`` plus
  ``servo.validation_disparity_px_per_mm`` (at the initial focal length,
  growing as the square of the focal length) per millimetre the arm moved.
  One camera's displaced corner breaks it; a real move does not.

A rejected look is taken again. If a later look agrees with one rejected
since the last accepted look (each corner within ``n sqrt(2) sigma`` of it)
the change was real (the head was bumped, the model is wrong, or the last
accepted look was itself the outlier) and the look is used; if it passes the
checks, the rejected one was an outlier. Two outliers agree only by chance
(each displaces a corner drawn at random in a random direction). Once a rejected look has turned out to be an outlier in a trial (the look
after it passed the checks), every decision is taken from the consensus of at
least ``servo.consensus_looks`` looks at one pose (``consensus_look``: each
corner the mean of the looks that agree on it), validated in its turn. A clean look is never rejected: the
thresholds sit far outside the tracker's noise, so a trial without outliers
or disturbances sees exactly the looks it saw before validation existed.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.rig.pseudo_image import PAPER, compute_pseudo_image, relative_stereo_disparity
from activeeye_drake.servo.protocol import CAMERAS, Look
from activeeye_drake.values import CopiesContainers

TARGET_MOVED = "target_moved"
OFF_PREDICTION = "off_prediction"
STEREO_DISAGREEMENT = "stereo_disagreement"
CONFIRMED = "confirmed"        # a rejected look's change seen again: believed
REASONS = (TARGET_MOVED, OFF_PREDICTION, STEREO_DISAGREEMENT)


@dc.dataclass(frozen=True)
class ValidationLimits:
    """What the checks compare against; sigmas per (u, v) in px."""

    target_sigma_px: np.ndarray
    reference_sigma_px: np.ndarray
    sigmas: float = 10.0
    model_error: float = 0.3
    disparity_px_per_mm: float = 0.1
    initial_focal_mm: float = 25.0
    min_abs_v_px: float = 40.0
    rsd_method: str = PAPER


@dc.dataclass(frozen=True)
class Refusal:
    """Why a look was refused: the check (one of ``REASONS``) and, for the
    target check, the camera; with ``jump_px``, how far a confirmed change
    moved the target."""

    reason: str
    camera: str = ""
    jump_px: float = 0.0

    @property
    def message(self) -> str:
        return f"{self.reason} ({self.camera})" if self.camera else self.reason


@dc.dataclass
class ValidationState(CopiesContainers):
    """What validation remembers between looks (in the executor's Memory)."""

    target_uv: dict | None = None     # camera -> (2,) at the last accepted look
    time_s: float = float("nan")      # that look's capture time, s
    disparity_px: float | None = None  # the relative vertical disparity there
    head_moved: bool = True           # a head or lens command since (no target baseline)
    arm_moved_m: float = 0.0          # how far the arm was commanded since
    # The looks rejected since the last accepted one, with their Refusals.
    suspects: list = dc.field(default_factory=list)
    rejected: dict = dc.field(default_factory=dict)   # reason -> count
    # Set when a rejected look's change was seen again and believed: why it
    # had been rejected (the executor tells the controller, then clears it).
    confirmed: Refusal | None = None
    # Rejected looks that the next accepted look showed were outliers (it
    # passed the checks, rather than confirming them).
    outliers: int = 0

    def commanded_arm(self, move_m: np.ndarray) -> None:
        self.arm_moved_m += float(np.linalg.norm(move_m))

    def commanded_head(self) -> None:
        self.head_moved = True


def relative_vertical_disparity(look: Look) -> float | None:
    """``(v_left - v_right)`` of the reference corner less the target's, px
    (None when a corner is missing in a camera)."""
    corners = [look.target_uv.get(c) for c in CAMERAS] + [look.reference_uv.get(c)
                                                            for c in CAMERAS]
    if any(c is None for c in corners):
        return None
    (tl, tr), (rl, rr) = corners[:2], corners[2:]
    return float((rl[1] - rr[1]) - (tl[1] - tr[1]))


def pseudo_image_sigma(look: Look, limits: ValidationLimits) -> np.ndarray:
    """The tracker's sigma carried into the pseudo-image ``u`` (3,) at this
    look's corners: the first two components are left-image differences, the
    third eq. (1), by central differences."""
    st, sr = limits.target_sigma_px, limits.reference_sigma_px
    sigma = np.array([np.hypot(st[0], sr[0]), np.hypot(st[1], sr[1]), 0.0])
    corners = {("left_camera", "t"): look.target_uv["left_camera"],
               ("left_camera", "r"): look.reference_uv["left_camera"],
               ("right_camera", "t"): look.target_uv["right_camera"],
               ("right_camera", "r"): look.reference_uv["right_camera"]}
    order = list(corners)

    def rsd(points):
        return relative_stereo_disparity(*(points[k] for k in order), 0.0)

    base = {k: np.asarray(v, float) for k, v in corners.items()}
    variance = 0.0
    for key in order:
        s = st if key[1] == "t" else sr
        for axis in range(2):
            h = 1e-3
            plus = {k: v.copy() for k, v in base.items()}
            minus = {k: v.copy() for k, v in base.items()}
            plus[key][axis] += h
            minus[key][axis] -= h
            try:
                slope = (rsd(plus) - rsd(minus)) / (2 * h)
            except (ValueError, ZeroDivisionError):
                return np.full(3, np.inf)
            variance += (slope * s[axis]) ** 2
    sigma[2] = np.sqrt(variance)
    return sigma


def check_look(limits: ValidationLimits, state: ValidationState, look: Look,
               prediction: tuple | None, focal_mm: float,
               target_motion: dict | None = None) -> Refusal | None:
    """Why the look must not be used (None when it may), by the checks above.
    ``prediction``: the controller's ``(u before its last move, the change
    its model predicts)``, or None when it has no model of that move.
    ``target_motion``: how the controller expects the target to move in
    each camera, px/s (None: still): the target check then allows for it."""
    n = limits.sigmas * np.sqrt(2.0)
    if not state.head_moved and state.target_uv is not None:
        for camera in CAMERAS:
            before, now = state.target_uv.get(camera), look.target_uv.get(camera)
            if before is None or now is None:
                continue
            if target_motion is not None and camera in target_motion \
                    and np.isfinite(look.time_s - state.time_s):
                before = before + np.asarray(target_motion[camera]) * (look.time_s
                                                                       - state.time_s)
            if np.any(np.abs(np.asarray(now) - before) > n * limits.target_sigma_px):
                return Refusal(TARGET_MOVED, camera)
    disparity = relative_vertical_disparity(look)
    if not state.head_moved and disparity is not None and state.disparity_px is not None:
        sigma_d = np.sqrt(2 * limits.target_sigma_px[1] ** 2
                          + 2 * limits.reference_sigma_px[1] ** 2)
        per_mm = limits.disparity_px_per_mm * (focal_mm / limits.initial_focal_mm) ** 2
        allowed = n * sigma_d + per_mm * 1000.0 * state.arm_moved_m
        if abs(disparity - state.disparity_px) > allowed:
            return Refusal(STEREO_DISAGREEMENT)
    if prediction is not None and look.u is not None and disparity is not None:
        u_before, change = (np.asarray(x, float) for x in prediction)
        # A model a fraction wrong errs by that fraction of the whole move's
        # image change, in any component (the rows share the move).
        allowed = (n * pseudo_image_sigma(look, limits)
                   + limits.model_error * float(np.linalg.norm(change)))
        if np.any(np.abs(np.asarray(look.u) - (u_before + change)) > allowed):
            return Refusal(OFF_PREDICTION)
    return None


def consensus_look(looks: list[Look], limits: ValidationLimits) -> Look | None:
    """The consensus of looks taken at one pose, or None while there is none
    yet: each corner, in each camera, is the mean of the largest group of
    looks that agree on it (within ``n sqrt(2) sigma`` of each other), at
    least two; the pseudo-image is computed again from those corners (eq. 1;
    one displaced coordinate of eight spoils a look's pseudo-image), the
    sizes are the medians, the time and reasons the last look's. Two outliers
    agree only by chance (each displaces a corner drawn at random in a random
    direction), so one corrupted look among several is outvoted, never
    averaged in."""
    last = looks[-1]
    n = limits.sigmas * np.sqrt(2.0)

    def agreed(name: str, sigma: np.ndarray) -> dict | None:
        out = {}
        for c in CAMERAS:
            if getattr(last, name).get(c) is None:
                out[c] = None
                continue
            values = [np.asarray(getattr(x, name)[c], float) for x in looks
                      if getattr(x, name).get(c) is not None]
            best: list = []
            for v in values:
                group = [w for w in values if np.all(np.abs(w - v) <= n * sigma)]
                if len(group) > len(best):
                    best = group
            if len(best) < 2:
                return None
            out[c] = np.mean(best, axis=0)
        return out

    target = agreed("target_uv", limits.target_sigma_px)
    reference = agreed("reference_uv", limits.reference_sigma_px)
    if target is None or reference is None:
        return None

    def finite_median(values) -> float:
        values = [v for v in values if np.isfinite(v)]
        return float(np.median(values)) if values else float("nan")

    u = last.u
    if u is not None and all(v is not None for v in (*target.values(), *reference.values())):
        if limits.rsd_method == PAPER:
            pseudo = compute_pseudo_image(target["left_camera"], reference["left_camera"],
                                          target["right_camera"], reference["right_camera"],
                                          PAPER, limits.min_abs_v_px)
            u = pseudo.u if pseudo.valid else None
        else:
            u = np.median(np.stack([x.u for x in looks if x.u is not None]), axis=0)
    sizes = {c: finite_median([x.target_sizes_px.get(c, np.nan) for x in looks])
             for c in last.target_sizes_px}
    return dc.replace(last, u=u, target_uv=target, reference_uv=reference,
                      target_size_px=finite_median([x.target_size_px for x in looks]),
                      target_sizes_px=sizes)


def agrees(limits: ValidationLimits, a: Look, b: Look) -> bool:
    """Two looks at the same pose see the same corners (within the noise)."""
    n = limits.sigmas * np.sqrt(2.0)
    for corners, sigma in (("target_uv", limits.target_sigma_px),
                           ("reference_uv", limits.reference_sigma_px)):
        for camera in CAMERAS:
            p, q = getattr(a, corners).get(camera), getattr(b, corners).get(camera)
            if (p is None) != (q is None):
                return False
            if p is not None and np.any(np.abs(np.asarray(p) - q) > n * sigma):
                return False
    return True


def validate(limits: ValidationLimits, state: ValidationState, look: Look,
             prediction: tuple | None, focal_mm: float,
             target_motion: dict | None = None) -> str:
    """Checks a look and updates ``state``: '' when the look may be used
    (it becomes the new baseline), else why it is rejected (counted)."""
    refusal = check_look(limits, state, look, prediction, focal_mm, target_motion)
    confirmed = None
    if refusal is not None:
        seen = next((why for suspect, why in state.suspects if agrees(limits, look, suspect)),
                    None)
        if seen is not None:
            state.rejected[CONFIRMED] = state.rejected.get(CONFIRMED, 0) + 1
            confirmed = state.confirmed = _confirmed(state, look, seen)
            refusal = None
    if refusal is not None:
        state.rejected[refusal.reason] = state.rejected.get(refusal.reason, 0) + 1
        state.suspects.append((look, refusal))
        return refusal.message
    state.target_uv = {c: (None if look.target_uv.get(c) is None
                           else np.array(look.target_uv[c], float)) for c in CAMERAS}
    state.disparity_px = relative_vertical_disparity(look)
    state.time_s = look.time_s
    if confirmed is None:
        state.outliers += len(state.suspects)
    state.head_moved, state.arm_moved_m, state.suspects = False, 0.0, []
    return ""


def _confirmed(state: ValidationState, look: Look, why: Refusal) -> Refusal:
    """What a change seen twice means, for the controller: ``why`` it was
    rejected, with (for the target) how far it jumped, px."""
    if why.reason != TARGET_MOVED or state.target_uv is None:
        return why
    jumps = [float(np.max(np.abs(np.asarray(look.target_uv[c]) - state.target_uv[c])))
             for c in CAMERAS if look.target_uv.get(c) is not None
             and state.target_uv.get(c) is not None]
    return dc.replace(why, jump_px=max(jumps, default=0.0))
