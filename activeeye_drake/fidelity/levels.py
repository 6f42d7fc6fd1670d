"""The fidelity levels: what a trial's trackers see and how its arm, head and
lenses move, two choices, decided here and nowhere else.

- Observations (``sensor.fidelity``): ``rendered``, cameras render images
  (with ``sensor.renderer``'s engine) and the trackers measure them; or
  ``projected``, each observation is the corners' true projection plus
  ``perception.error_model``.
- Motion (the scenario's ``motion``): ``dynamic``, the MultibodyPlant's
  dynamics under the joints' PD servos and differential IK, integrated by a
  Simulator; or ``ideal``, each move exact along a joint-space profile,
  simulated from one event to the next (:mod:`activeeye_drake.fidelity.kinematic`).

``sensor.fidelity: kinematic`` is the shorthand for projected observations on
ideal motion, the level of the studies of thousands of trials; every level
builds the same servo, estimator, cameras and trackers. The diagram, the
trial runner, the command line and the pages ask :func:`level_of` (or
:func:`level_of_tree` for a manifest's scenario) what to build.
"""

from __future__ import annotations

import dataclasses as dc

from activeeye_drake.registry import render_engine
from activeeye_drake.scenario import Scenario, ScenarioError
from activeeye_drake.scenario.rig import SHORTHAND_FIDELITY, expand_fidelity

# Keys the scenario gained after campaigns were published, with the value
# that means what those campaigns did: a campaign's scenario is the same
# whether it spells them out or not (provenance.scenario_hash).
ADDED_KEYS_AT_THEIR_DEFAULT = ((("motion",), "dynamic"), (("sensor", "renderer"), "vtk"),
                               (("disk", "corner_radius_mm"), 2.5),
                               (("arm_effects", "repeatability_mm"), 0.0),
                               (("arm_effects", "joint_offset_deg"), 0.0),
                               (("arm_effects", "backlash_deg"), 0.0),
                               (("arm_effects", "offset_removal_error"), 0.0),
                               (("trial", "wall_time_limit_s"), 600.0),
                               (("sensor", "pixel_height_mm"), None),
                               (("target_motion",), {}),
                               (("trial", "pursuit_s"), 0.0),
                               (("trial", "pursuit_sample_s"), 0.1),
                               (("servo", "continuous"), False),
                               (("servo", "continuous_period_s"), 0.1))


def without_implied_keys(tree: dict) -> dict:
    """A scenario as plain data (a parsed YAML mapping) less what it says
    without saying it: the keys of ADDED_KEYS_AT_THEIR_DEFAULT at those
    values, and ``motion: ideal`` where ``sensor.fidelity: kinematic``
    implies it. Changes and returns ``tree``."""
    for path, default in ADDED_KEYS_AT_THEIR_DEFAULT:
        *parents, leaf = path
        branches = [tree]
        for parent in parents:
            branch = branches[-1].get(parent) if isinstance(branches[-1], dict) else None
            branches.append(branch)
        if isinstance(branches[-1], dict) and leaf in branches[-1] \
                and branches[-1][leaf] == default:
            del branches[-1][leaf]
            # A section the key alone made is no difference either.
            for parent, branch, owner in zip(parents[::-1], branches[:0:-1], branches[-2::-1]):
                if branch == {}:
                    del owner[parent]
    sensor = tree.get("sensor")
    fidelity = sensor.get("fidelity") if isinstance(sensor, dict) else None
    if fidelity in SHORTHAND_FIDELITY and tree.get("motion") == SHORTHAND_FIDELITY[fidelity][1]:
        del tree["motion"]
    return tree


# The keys that set a trial's level (read by level_of_tree).
LEVEL_KEYS = (("motion",), ("sensor", "fidelity"), ("sensor", "renderer"))


def without_level_keys(tree: dict) -> dict:
    """A scenario as plain data less the keys that set its level (LEVEL_KEYS):
    how its trials run apart from their level. Changes and returns ``tree``."""
    for *parents, leaf in LEVEL_KEYS:
        branch = tree
        for parent in parents:
            branch = branch.get(parent) if isinstance(branch, dict) else None
        if isinstance(branch, dict):
            branch.pop(leaf, None)
    return tree


@dc.dataclass(frozen=True)
class Level:
    """One trial's fidelity level."""

    # "rendered" or "projected".
    observations: str
    # "dynamic" or "ideal".
    motion: str
    # The render engine ("vtk" or "gl") of whatever the rig renders.
    renderer: str = "vtk"

    @property
    def renders(self) -> bool:
        """Whether the trackers measure rendered images."""
        return self.observations == "rendered"

    @property
    def ideal_motion(self) -> bool:
        """Whether the arm, head and lenses move ideally, event to event
        (no plant dynamics, no Simulator, no PD servos or differential IK)."""
        return self.motion == "ideal"

    @property
    def has_renderer(self) -> bool:
        """Whether the rig's SceneGraph gets a render engine: where the
        trackers see images, and at the projected level on dynamic motion
        (for the pictures and videos of ``activeeye trial``)."""
        return self.renders or not self.ideal_motion

    @property
    def simulated(self) -> bool:
        """Whether a Simulator advances the trial (its periodic events, Meshcat,
        the look recorder, ``run_trial``'s ``during``)."""
        return not self.ideal_motion

    @property
    def name(self) -> str:
        """The level as pages and messages name it: ``rendered``,
        ``projected``, ``kinematic`` (projected on ideal motion), or
        ``rendered, ideal motion``; a rendered level with the GL engine
        says so (``rendered (gl)``)."""
        if not self.renders:
            return "kinematic" if self.ideal_motion else "projected"
        engine = "" if self.renderer == "vtk" else f" ({self.renderer})"
        return f"rendered{engine}" + (", ideal motion" if self.ideal_motion else "")


def check_renderer_available(level: Level) -> None:
    """Raises ScenarioError (one line) where the level renders and this
    machine cannot render with its engine (the GL engine with no display):
    before any work."""
    if level.has_renderer:
        problem = render_engine(level.renderer).problem()
        if problem is not None:
            raise ScenarioError(problem)


def level_of(scenario: Scenario) -> Level:
    """The level a scenario's trials run at."""
    return _level(scenario.sensor.fidelity, scenario.motion, scenario.sensor.renderer)


def level_of_tree(tree: dict) -> Level:
    """The level of a scenario given as plain data (a manifest's, where
    keys at their defaults may be absent)."""
    sensor = tree.get("sensor") or {}
    return _level(str(sensor.get("fidelity", "rendered")), str(tree.get("motion", "dynamic")),
                  str(sensor.get("renderer", "vtk")))


def _level(fidelity: str, motion: str, renderer: str) -> Level:
    return Level(*expand_fidelity(fidelity, motion), renderer)
