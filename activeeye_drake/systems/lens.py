"""A motorised zoom lens: the focal length follows its command at a finite rate."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from activeeye_drake.rig.optics import step_focal_length
from activeeye_drake.scenario import LensConfig


class ZoomLens(LeafSystem):
    """Input ``focal_length_command_mm`` (1); output ``focal_length_mm`` (1), the
    lens's true focal length (discrete state, updated every lens period).

    ``focal_scale`` models a lens that is not the nominal one: at command f it
    settles at ``focal_scale * f`` (the focal mismatch between two lenses).
    :meth:`Jam` makes a lens whose travel ends early (a worn or jammed zoom
    motor): it never goes past a focal length, whatever its command.
    """

    def __init__(self, config: LensConfig, focal_scale: float = 1.0):
        super().__init__()
        self._config = config
        self._command = self.DeclareVectorInputPort("focal_length_command_mm", 1)
        self._scale = self.DeclareNumericParameter(BasicVector([float(focal_scale)]))
        self._travel_end = self.DeclareNumericParameter(BasicVector([float("inf")]))
        self._focal = self.DeclareDiscreteState(
            BasicVector([float(focal_scale) * config.initial_focal_length_mm]))
        self.DeclareStateOutputPort("focal_length_mm", self._focal)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=config.update_period_s, offset_sec=0.0, update=self._step)

    def SetFocalScale(self, context, focal_scale: float) -> None:
        """A lens of another scale (per context), starting at its initial focal length."""
        context.get_mutable_numeric_parameter(self._scale).SetAtIndex(0, focal_scale)
        context.SetDiscreteState(self._focal, [focal_scale * self._config.initial_focal_length_mm])

    def Jam(self, context, focal_mm: float) -> None:
        """From now on (in this context) the lens goes no longer than ``focal_mm``."""
        context.get_mutable_numeric_parameter(self._travel_end).SetAtIndex(0, focal_mm)

    def Advance(self, context, dt_s: float) -> float:
        """Moves the lens (in ``context``) to where it is ``dt_s`` s later,
        its command held meanwhile: the kinematic level's ideal lens, which
        travels at its rate exactly (no steps). Returns how long it still
        travels after that (0 at its command or a travel limit), s."""
        focal = self._after(context, dt_s)
        context.SetDiscreteState(self._focal, [focal])
        goal = self._after(context, float("inf"))
        return abs(goal - focal) / self._config.zoom_rate_mm_per_s

    def _after(self, context, dt_s: float) -> float:
        c = self._config
        scale = context.get_numeric_parameter(self._scale).GetAtIndex(0)
        current = context.get_discrete_state(self._focal).GetAtIndex(0)
        command = scale * self._command.Eval(context)[0]
        travel_end = context.get_numeric_parameter(self._travel_end).GetAtIndex(0)
        return step_focal_length(current, command, c.zoom_rate_mm_per_s, dt_s,
                                 scale * c.min_focal_length_mm,
                                 min(scale * c.max_focal_length_mm, travel_end))

    def _step(self, context, discrete_state):
        c = self._config
        scale = context.get_numeric_parameter(self._scale).GetAtIndex(0)
        current = context.get_discrete_state(self._focal).GetAtIndex(0)
        command = scale * self._command.Eval(context)[0]
        travel_end = context.get_numeric_parameter(self._travel_end).GetAtIndex(0)
        discrete_state.get_mutable_vector(self._focal).SetAtIndex(
            0, step_focal_length(current, command, c.zoom_rate_mm_per_s,
                                 c.update_period_s, scale * c.min_focal_length_mm,
                                 min(scale * c.max_focal_length_mm, travel_end)))
