"""The pseudo-image of a stereo pair, from the two cameras' observations."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from activeeye_drake.rig.pseudo_image import PseudoImage, compute_pseudo_image


class PseudoImageSystem(LeafSystem):
    """Inputs ``left_observation`` and ``right_observation``
    (CameraObservation); output ``pseudo_image`` (PseudoImage), invalid with a
    reason when a corner is missing, the two frames differ in time, or the
    rsd's ratio is ill-conditioned."""

    def __init__(self, method: str, min_abs_v_px: float):
        super().__init__()
        self._method = method
        self._min_abs_v_px = min_abs_v_px
        self._left = self.DeclareAbstractInputPort("left_observation",
                                                   AbstractValue.Make(object()))
        self._right = self.DeclareAbstractInputPort("right_observation",
                                                    AbstractValue.Make(object()))
        # A function of the two observations alone (not of time).
        self.DeclareAbstractOutputPort(
            "pseudo_image", lambda: AbstractValue.Make(PseudoImage(valid=False)), self._calc,
            prerequisites_of_calc={self.input_port_ticket(port.get_index())
                                   for port in (self._left, self._right)})

    def _calc(self, context, output):
        left, right = self._left.Eval(context), self._right.Eval(context)
        for name, observation in (("left", left), ("right", right)):
            if not observation.valid:
                output.set_value(PseudoImage(valid=False, reason=f"{name}: {observation.reason}",
                                             time_s=observation.time_s))
                return
        corners = (left.target_uv, left.reference_uv, right.target_uv, right.reference_uv)
        if not all(np.all(np.isfinite(c)) for c in corners):
            output.set_value(PseudoImage(valid=False, reason="a corner is not finite",
                                         time_s=left.time_s))
            return
        if left.time_s != right.time_s:
            output.set_value(PseudoImage(
                valid=False, reason=f"frames not simultaneous ({left.time_s}, {right.time_s})"))
            return
        scale = left.target.right_edge_height_px / right.target.right_edge_height_px
        output.set_value(compute_pseudo_image(
            left.target_uv, left.reference_uv, right.target_uv, right.reference_uv,
            method=self._method, min_abs_v_px=self._min_abs_v_px,
            vertical_scale=float(scale) if np.isfinite(scale) else float("nan"),
            time_s=left.time_s))
