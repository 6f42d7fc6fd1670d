"""The scenario: every number that defines a simulated experiment, loaded from YAML.

A scenario is a tree of dataclasses read with Drake's ``yaml_load_typed``, so an
unknown key, a missing structure or a wrong type is an error for free. Values
are checked once, when loaded, and any bad one raises :class:`ScenarioError`
with a one-line message that names it: a field's own range or choices are
declared with the field (``positive(0.7)``, ``one_of(...)``: see
``field_checks``), and :func:`validate_scenario` holds the rules that relate
several fields.

By concern: ``rig`` (lens, sensor, head, arm, disks, perception),
``servo_config`` (the executor's shared knobs, the law and estimator by tag),
``experiment`` (trial, campaign, the Scenario itself), ``loader`` (YAML in,
types checked), ``validation`` (the rules across fields), ``numbers`` (a
number by its dotted key, for sweeps). What a tag may name is the registry's
(``activeeye_drake.registry``).
"""

from activeeye_drake.registry import (ControlLaw, JacobianEstimatorConfig, control_laws,
                                      default_control_law, default_jacobian_estimator,
                                      jacobian_estimators, register_control_law,
                                      register_jacobian_estimator, schema_type)
from activeeye_drake.scenario.errors import ScenarioError
from activeeye_drake.scenario.rig import (FIDELITY_LEVELS, ArmConfig, ArmEffectsConfig, DiskConfig,
                                          DiskErrorModel, HeadConfig, LensConfig,
                                          MountingImperfections, PerceptionConfig, PoseConfig,
                                          SensorConfig, TrackerErrorModel, disk_error_model)
from activeeye_drake.scenario.servo_config import (MOVED_SERVO_KEYS, ServoConfig,
                                                   default_method, estimator_name,
                                                   law_of_method, law_variant, method_names)
from activeeye_drake.scenario.experiment import (HEADS, MOTIONS, CampaignConfig, HeadTurnConfig,
                                                 Scenario, SweepConfig, TrialConfig,
                                                 TrialRandomization)
from activeeye_drake.scenario.numbers import scenario_number, set_scenario_number
from activeeye_drake.scenario.validation import validate_scenario
from activeeye_drake.scenario.loader import DuplicateKey, TagsAsKeys, law_schema, load_scenario

__all__ = [
    "ArmConfig", "ArmEffectsConfig", "CampaignConfig", "ControlLaw", "DiskConfig", "DiskErrorModel",
    "DuplicateKey", "FIDELITY_LEVELS", "HEADS", "HeadConfig", "HeadTurnConfig",
    "JacobianEstimatorConfig", "LensConfig", "MOTIONS", "MOVED_SERVO_KEYS",
    "MountingImperfections", "PerceptionConfig", "PoseConfig", "Scenario", "ScenarioError",
    "SensorConfig", "ServoConfig", "SweepConfig", "TagsAsKeys", "TrackerErrorModel",
    "TrialConfig", "TrialRandomization", "control_laws", "default_control_law",
    "default_jacobian_estimator", "default_method", "disk_error_model", "estimator_name",
    "jacobian_estimators", "law_of_method", "law_schema", "law_variant", "load_scenario",
    "method_names", "register_control_law", "register_jacobian_estimator", "schema_type",
    "scenario_number", "set_scenario_number", "validate_scenario",
]
