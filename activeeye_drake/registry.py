"""What a scenario names by YAML tag: control laws and Jacobian estimators.

Each kind is a base class here (:class:`ControlLaw`,
:class:`JacobianEstimatorConfig`) whose dataclass subclasses are registered
under their class names as tags (``!Uncalibrated {}``, ``!Rls {forgetting:
0.9}``), the built-in ones by the modules that define them and a user's by
their plugin (``--plugin``), in the same way. A scenario field declared as a
kind's base takes any registered variant: the registry is data that the
schema reads when a scenario is loaded or written (:func:`tagged_schema`),
never annotations rewritten at import. One variant of each kind is declared
its default (``register_control_law(default=True)``), and a field left out
of a scenario is that one.
"""

from __future__ import annotations

import dataclasses as dc
import typing


class RegistryError(ValueError):
    """A variant registered twice, or not a dataclass of its kind."""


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
    # It holds the reference corner against a moving target for
    # trial.pursuit_s once it has acquired it:
    pursues: typing.ClassVar[bool] = False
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

    def make_controller(self, servo, head) -> typing.Any:
        """The law's Controller for ``servo`` (``scenario.ServoConfig``) and
        the head's specification (``servo.protocol.HeadFacts``)."""
        raise NotImplementedError


class JacobianEstimatorConfig:
    """The YAML config of a Jacobian estimator (``servo.estimator``, each of
    ``campaign.estimators``): a dataclass subclass registered with
    :func:`register_jacobian_estimator` under its class name as tag, e.g.
    ``!Rls {forgetting: 0.9}``. Its fields are the estimator's knobs, and
    :meth:`make_estimator` gives the object that learns J (the
    ``servo.protocol.JacobianEstimator`` methods), which may be the config
    itself where the estimator keeps nothing beyond its estimates."""

    # What a study page says the estimator is (Markdown, one sentence).
    description: typing.ClassVar[str] = ""

    def make_estimator(self) -> typing.Any:
        """The estimator this config describes."""
        raise NotImplementedError

    def name(self) -> str:
        """What records, pages and ``--json`` call the estimator: its tag,
        and the fields set away from their defaults, e.g. ``Rls`` or
        ``Rls(forgetting=0.8)``."""
        changed = []
        for field in dc.fields(self):
            default = (field.default if field.default is not dc.MISSING
                       else field.default_factory())
            value = getattr(self, field.name)
            if value != default:
                changed.append(f"{field.name}={value!r}")
        return type(self).__name__ + (f"({', '.join(changed)})" if changed else "")

    def label(self) -> str:
        """The configuration in full, every field, as a campaign's key names
        it (``Rls(forgetting=0.9, min_step_m=0.0015)``): two configurations
        with one label are one estimator."""
        return repr(self)


# Each kind's registered variants, the default first.
_REGISTERED: dict[type, list[type]] = {ControlLaw: [], JacobianEstimatorConfig: []}
_DEFAULT: dict[type, type] = {}
_KIND_NAMES = {ControlLaw: "ControlLaw", JacobianEstimatorConfig: "JacobianEstimatorConfig"}


def kinds() -> tuple[type, ...]:
    """The base classes a scenario field can be declared as to take a tag."""
    return tuple(_REGISTERED)


def register(base: type, cls: type, *, default: bool = False) -> type:
    """Makes ``cls``, a dataclass subclass of ``base``, a tag of every field
    declared ``base`` (or a list of it). ``default``: the variant a field
    left out of a scenario takes. Raises RegistryError for a class that is
    not a dataclass of the kind, or for a tag another module registered."""
    if base not in _REGISTERED:
        raise RegistryError(f"{base!r} is not a kind of tagged variant")
    if not (isinstance(cls, type) and issubclass(cls, base) and dc.is_dataclass(cls)):
        raise RegistryError(f"{cls!r} is not a {_KIND_NAMES[base]} dataclass")
    # Drake's loader reads a field's type from the dataclass field: resolve
    # the annotations a module with ``from __future__ import annotations``
    # leaves as strings.
    for name, schema in typing.get_type_hints(cls).items():
        if name in cls.__dataclass_fields__:
            cls.__dataclass_fields__[name].type = schema
    for kind, variants in _REGISTERED.items():
        for existing in variants:
            if existing.__name__ != cls.__name__:
                continue
            if (existing.__module__, existing.__qualname__) != (cls.__module__, cls.__qualname__):
                # One tag, one variant: a second module's class of the same
                # name would silently take the first one's place everywhere.
                raise RegistryError(f"the tag !{cls.__name__} is registered twice, by "
                                    f"{existing.__module__} and by {cls.__module__}")
    variants = _REGISTERED[base]
    names = [v.__name__ for v in variants]
    if cls.__name__ in names:
        variants[names.index(cls.__name__)] = cls      # the same class, imported again
    else:
        variants.append(cls)
    if default:
        _DEFAULT[base] = cls
    if base in _DEFAULT:
        variants.sort(key=lambda v: v.__name__ != _DEFAULT[base].__name__)
    return cls


def _decorator(base: type, cls, default: bool):
    if cls is None:
        return lambda c: register(base, c, default=default)
    return register(base, cls, default=default)


def register_control_law(cls: type | None = None, *, default: bool = False):
    """Class decorator: a ControlLaw dataclass becomes a tag of
    ``servo.controller`` and ``campaign.methods``
    (``@register_control_law``, or ``@register_control_law(default=True)``
    for the law a scenario runs unless it names one)."""
    return _decorator(ControlLaw, cls, default)


def register_jacobian_estimator(cls: type | None = None, *, default: bool = False):
    """Class decorator: a JacobianEstimatorConfig dataclass becomes a tag of
    ``servo.estimator`` and ``campaign.estimators``."""
    return _decorator(JacobianEstimatorConfig, cls, default)


def registered(base: type) -> list[type]:
    """A kind's registered variants, its default first."""
    return list(_REGISTERED[base])


def default_variant(base: type):
    """A fresh config of a kind's default variant."""
    if base not in _DEFAULT:
        raise RegistryError(f"no {_KIND_NAMES[base]} is registered as the default")
    return _DEFAULT[base]()


def default_control_law() -> ControlLaw:
    return default_variant(ControlLaw)


def default_jacobian_estimator() -> JacobianEstimatorConfig:
    return default_variant(JacobianEstimatorConfig)


def control_laws() -> list[type]:
    """The registered control laws: the built-in ones (``activeeye_drake.servo``
    registers them, imported with the package) and any a plugin registered."""
    return registered(ControlLaw)


def jacobian_estimators() -> list[type]:
    """The registered Jacobian estimators, built-in and a plugin's."""
    return registered(JacobianEstimatorConfig)


def schema_type(declared):
    """The type the YAML schema reads for a declared field type: a field of
    a kind's base (or a list of them) takes any registered variant, by its
    tag (the Union of the registry as it is now); any other type as declared."""
    if declared in _REGISTERED:
        variants = _REGISTERED[declared]
        return typing.Union[tuple(variants)] if variants else declared
    if typing.get_origin(declared) is list and typing.get_args(declared)[0] in _REGISTERED:
        return list[schema_type(typing.get_args(declared)[0])]
    return declared


# The declared type of every field that takes a tag: (holder, name) -> type.
_DECLARED: dict[tuple[type, str], typing.Any] = {}


def _tagged_fields(holder: type, seen: set) -> list[tuple[type, dc.Field]]:
    """The fields of ``holder`` and of every dataclass under it declared as
    a kind (or a list of one), with each declared type kept in _DECLARED."""
    if holder in seen or not dc.is_dataclass(holder):
        return []
    seen.add(holder)
    found = []
    hints = typing.get_type_hints(holder)
    for field in dc.fields(holder):
        declared = _DECLARED.get((holder, field.name), hints.get(field.name))
        if schema_type(declared) is not declared or declared in _REGISTERED or (
                typing.get_origin(declared) is list
                and typing.get_args(declared)[0] in _REGISTERED):
            _DECLARED[(holder, field.name)] = declared
            found.append((holder, field))
        elif dc.is_dataclass(declared):
            found += _tagged_fields(declared, seen)
    return found


def tagged_schema(root: type) -> type:
    """``root`` (a dataclass schema) with every field declared as a kind
    reading the registry: Drake's YAML reads and writes a dataclass field's
    type, so those fields are given the registered variants' Union before a
    scenario is read or written. Returns ``root``."""
    for holder, field in _tagged_fields(root, set()):
        field.type = schema_type(_DECLARED[(holder, field.name)])
    return root


# ---- render engines, named by sensor.renderer --------------------------------

class RenderEngine:
    """A Drake render engine as ``sensor.renderer`` names it (``vtk``,
    ``gl``): a class registered with :func:`register_render_engine` under its
    ``name``, knowing how to make the engine, what it needs of the machine
    and of each render call, and what it costs a process."""

    # What sensor.renderer calls it.
    name: typing.ClassVar[str] = ""
    # A local campaign worker that renders with it is replaced after this
    # many trials (None: it runs as many as it is given).
    trials_per_process: typing.ClassVar[int | None] = None

    def problem(self) -> str | None:
        """Why this machine cannot render with it (one line, said before any
        work), or None."""
        return None

    def make(self, clear_colour, lights):
        """The engine, for ``SceneGraph.AddRenderer``, with the room's
        background colour (RGB in [0, 1]) and ``LightParameter`` lights."""
        raise NotImplementedError

    def before_render(self) -> None:
        """What each render call needs first (nothing, by default)."""


_RENDER_ENGINES: dict[str, type] = {}


def register_render_engine(cls: type) -> type:
    """Class decorator: a RenderEngine subclass becomes a value of
    ``sensor.renderer``, by its ``name``."""
    if not (isinstance(cls, type) and issubclass(cls, RenderEngine) and cls.name):
        raise RegistryError(f"{cls!r} is not a RenderEngine with a name")
    existing = _RENDER_ENGINES.get(cls.name)
    if existing is not None and (existing.__module__, existing.__qualname__) != (
            cls.__module__, cls.__qualname__):
        raise RegistryError(f"the render engine {cls.name!r} is registered twice, by "
                            f"{existing.__module__} and by {cls.__module__}")
    _RENDER_ENGINES[cls.name] = cls
    return cls


def render_engine_names() -> tuple[str, ...]:
    """The values sensor.renderer takes, in the order they were registered."""
    return tuple(_RENDER_ENGINES)


def render_engine(name: str) -> RenderEngine:
    """The render engine ``sensor.renderer`` names."""
    return _RENDER_ENGINES[name]()
