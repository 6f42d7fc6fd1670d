"""The pseudo-image of the paper's section 2: image differences and the
relative stereo disparity (rsd), on coordinates relative to the principal point.

Eq. (1), left camera the reference:

    rsd = (u_lt - u_lf) - (v_lt / v_rt * u_rt - v_lf / v_rf * u_rf)

and the pseudo-image vector ``u = [u_t - u_f, v_t - v_f, rsd]`` (left camera).
The ratios v_l / v_r blow up near the principal-point row and mean little
there, so they are guarded. Beside the paper's form this module offers a
better-conditioned one that scales both right-image points by one common
vertical scale, the ratio of one rigid edge's vertical extent in the two views.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.values import SharedOnCopy

# Method names a scenario may choose.
PAPER = "paper"
COMMON_SCALE = "common_scale"
METHODS = (PAPER, COMMON_SCALE)

# Default guard: |v| in the right image below this (px) makes eq. (1)'s ratio
# ill-conditioned (a 1 degree cyclotorsion alone moves a point 300 px from the
# centre by 5 px vertically).
DEFAULT_MIN_ABS_V_PX = 40.0


def _ratio(v_left: float, v_right: float, name: str, min_abs_v_px: float) -> float:
    if not abs(v_right) >= min_abs_v_px:
        raise ValueError(
            f"ill-conditioned ratio {name} = {v_left:.3f}/{v_right:.3f}: |{name.split('/')[1]}| "
            f"is below {min_abs_v_px} px (the point is too near the principal-point row)")
    return v_left / v_right


def relative_stereo_disparity(left_target, left_reference, right_target, right_reference,
                              min_abs_v_px: float = DEFAULT_MIN_ABS_V_PX) -> float:
    """The paper's eq. (1).

    Each argument is an ``(u, v)`` pair in pixels relative to the principal
    point (u right, v down): the target (t) and reference (f) points in the
    left (reference) and right cameras. Raises ValueError naming the ratio
    (``v_lt/v_rt`` or ``v_lf/v_rf``) when its denominator is within
    ``min_abs_v_px`` of zero.
    """
    (u_lt, v_lt), (u_lf, v_lf) = left_target, left_reference
    (u_rt, v_rt), (u_rf, v_rf) = right_target, right_reference
    ratio_t = _ratio(v_lt, v_rt, "v_lt/v_rt", min_abs_v_px)
    ratio_f = _ratio(v_lf, v_rf, "v_lf/v_rf", min_abs_v_px)
    return float((u_lt - u_lf) - (ratio_t * u_rt - ratio_f * u_rf))


def relative_stereo_disparity_common_scale(left_target, left_reference, right_target,
                                           right_reference, vertical_scale: float) -> float:
    """Eq. (1) with one vertical scale for both points:
    ``rsd = (u_lt - u_lf) - s (u_rt - u_rf)``, where ``s`` is the ratio of a
    rigid edge's vertical extent in the left view to that in the right view
    (what v_l / v_r estimates for each point, measured far better)."""
    if not (np.isfinite(vertical_scale) and 0.5 < vertical_scale < 2.0):
        raise ValueError(f"vertical scale {vertical_scale} is not a plausible left/right ratio")
    (u_lt, _), (u_lf, _) = left_target, left_reference
    (u_rt, _), (u_rf, _) = right_target, right_reference
    return float((u_lt - u_lf) - vertical_scale * (u_rt - u_rf))


def pseudo_image_vector(left_target, left_reference, rsd: float) -> np.ndarray:
    """``[u_t - u_f, v_t - v_f, rsd]`` in the left (reference) camera, px."""
    return np.array([left_target[0] - left_reference[0], left_target[1] - left_reference[1],
                     rsd], dtype=float)


@dc.dataclass(frozen=True)
class PseudoImage(SharedOnCopy):
    """The pseudo-image vector of one stereo pair, or why there is none."""

    valid: bool
    # [u_t - u_f, v_t - v_f, rsd], px; NaN when not valid.
    u: np.ndarray = dc.field(default_factory=lambda: np.full(3, np.nan))
    reason: str = ""
    # Capture time of the images it was measured from, s.
    time_s: float = float("nan")


def compute_pseudo_image(left_target, left_reference, right_target, right_reference,
                         method: str = PAPER, min_abs_v_px: float = DEFAULT_MIN_ABS_V_PX,
                         vertical_scale: float = float("nan"),
                         time_s: float = float("nan")) -> PseudoImage:
    """The pseudo-image from four centred points, by ``method`` (``paper``:
    eq. (1) with its guard; ``common_scale``: one vertical scale)."""
    try:
        if method == PAPER:
            rsd = relative_stereo_disparity(left_target, left_reference, right_target,
                                            right_reference, min_abs_v_px)
        elif method == COMMON_SCALE:
            rsd = relative_stereo_disparity_common_scale(left_target, left_reference,
                                                         right_target, right_reference,
                                                         vertical_scale)
        else:
            raise ValueError(f"unknown rsd method {method!r}; choose one of {METHODS}")
    except ValueError as e:
        return PseudoImage(valid=False, reason=str(e), time_s=time_s)
    return PseudoImage(valid=True, u=pseudo_image_vector(left_target, left_reference, rsd),
                       time_s=time_s)
