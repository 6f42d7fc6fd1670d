"""What the trackers see (``sensor.fidelity``), each one class knowing what it
asks of the rig it is built into:

- :class:`RenderedObservations` (``rendered``): the cameras render images
  with the scenario's render engine and the trackers measure them (OpenCV);
- :class:`ProjectedObservations` (``projected``): nothing is rendered for the
  trackers; each observation is the corners' true projection plus the
  rendered tracker's measured error model (``perception.error_model``).

``observations_of(level)`` gives a level's; a third kind is one class more,
registered by its name.
"""

from __future__ import annotations

import typing

from activeeye_drake.fidelity.levels import Level
from activeeye_drake.scenario import PerceptionConfig, TrackerErrorModel


class Observations:
    """What a trial's trackers see."""

    name: typing.ClassVar[str] = ""
    # Whether the trackers measure rendered pixels (else the cameras render
    # only the full frames a picture or a video asks for).
    renders: typing.ClassVar[bool] = True

    def tracker_error_model(self, perception: PerceptionConfig) -> TrackerErrorModel | None:
        """The error model each tracker adds to the true projection (None: it
        measures images)."""
        raise NotImplementedError


class RenderedObservations(Observations):
    """Rendered images, measured by the corner trackers."""

    name = "rendered"
    renders = True

    def tracker_error_model(self, perception):
        return None


class ProjectedObservations(Observations):
    """The true projection plus the rendered tracker's error model."""

    name = "projected"
    renders = False

    def tracker_error_model(self, perception):
        return perception.error_model


# The kinds by the name a level gives them (after the shorthand is decoded).
OBSERVATIONS: dict[str, type] = {o.name: o for o in (RenderedObservations,
                                                    ProjectedObservations)}


def observations_of(level: Level) -> Observations:
    """What a level's trackers see."""
    return OBSERVATIONS[level.observations]()
