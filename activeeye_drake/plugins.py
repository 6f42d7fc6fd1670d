"""A user's own control law or Jacobian estimator, from the user's own file:
the plugin API, and how a plugin is loaded.

``--plugin SPEC`` imports, before the scenario is read, a Python file
(``examples/ibvs_mean.py``), an importable module (``my_lab.laws``) or an
installed package's entry point in the group ``activeeye_drake.plugins``
(by its name: a lab's ``pyproject.toml`` declares ``[project.entry-points.
"activeeye_drake.plugins"] my_lab = "my_lab.methods"``, and ``pip install``
makes ``--plugin my_lab`` work), so that the tags it registers are known to
the scenario's loader; campaign workers (a local pool's and Dask's) import
the same plugins before their first trial. What a plugin is, for
provenance, is its file and that file's SHA-256: a campaign's manifest
records both, and a rerun with a plugin changed is refused, as a rerun with
another scenario is.

The stable surface a plugin imports from here:

- ``register_control_law``, ``ControlLaw``: a law's config (a dataclass,
  its fields the YAML keys), whose ``make_controller(servo, head)`` returns
  a ``Controller`` (``initial_state``, ``act``, ``summary``, ``prediction``)
  answering each ``Look`` and ``Situation`` with an action (``MoveArm``,
  ``TurnHead``, ``Zoom``, ``LookAgain``, ``Learn``, ``Done``, ``Fail``);
- ``register_jacobian_estimator``, ``JacobianEstimatorConfig``: an
  estimator's config, whose ``make_estimator()`` returns an object with
  ``initialise(du, dF)``, ``update(estimate, dF, du)``, ``rescale(estimate,
  k)`` and ``reprobes()``, each of the first three returning a
  ``JacobianEstimate`` (a method may take a ``step`` keyword too: the
  learning step, with its time and the arm's joints);
- the field rules a config declares its knobs with (``positive``,
  ``within``, ``at_least``, ``integer_at_least``, ``one_of``).
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import sys
import traceback
from pathlib import Path

from activeeye_drake.field_checks import (at_least, integer_at_least, one_of,  # noqa: F401
                                          positive, within)
from activeeye_drake.registry import (ControlLaw, JacobianEstimatorConfig,  # noqa: F401
                                      RegistryError, register_control_law,
                                      register_jacobian_estimator)
from activeeye_drake.scenario import ScenarioError
from activeeye_drake.servo.protocol import (FINAL_STAGE, PURSUIT_STAGE,  # noqa: F401
                                            Controller, ControllerSummary, Done,
                                            Fail, HeadFacts, JacobianEstimate,
                                            JacobianEstimator, Learn, LearnFromProbes,
                                            LearnFromStep, LookAgain, Look, MoveArm,
                                            RescaleForZoom, Situation, TurnHead, Zoom)

# Where an installed package declares its plugins (as pytest's are in pytest11).
ENTRY_POINT_GROUP = "activeeye_drake.plugins"

# The plugin API: what a plugin may import from here, kept as the package changes.
__all__ = [
    "ControlLaw", "Controller", "ControllerSummary", "Done", "Fail", "HeadFacts",
    "JacobianEstimate", "JacobianEstimator", "JacobianEstimatorConfig", "Learn",
    "LearnFromProbes", "LearnFromStep", "Look", "LookAgain", "MoveArm", "RescaleForZoom",
    "Situation", "TurnHead", "Zoom", "at_least", "integer_at_least", "one_of", "positive",
    "register_control_law", "register_jacobian_estimator", "within",
    # The stages the executor and the referee know by name.
    "FINAL_STAGE", "PURSUIT_STAGE",
    # Loading plugins.
    "ENTRY_POINT_GROUP", "Plugin", "check_same_plugins", "load_plugin", "load_plugins",
]


@dc.dataclass(frozen=True)
class Plugin:
    """A plugin as loaded: what the user named, the file imported, its hash."""

    spec: str
    path: str
    sha256: str
    module: str = ""      # the name it was imported under (sys.modules)

    def record(self) -> dict:
        """What a manifest keeps of it."""
        return dict(spec=self.spec, path=self.path, sha256=self.sha256)

    @property
    def importable(self) -> str:
        """How another process (a campaign worker) imports it: a file by its
        resolved path, a module by its name."""
        return self.path if _is_a_path(self.spec) else self.spec


# Loaded plugins by file, so that a worker (or a test) loading the same one
# twice imports it once.
_LOADED: dict[str, Plugin] = {}


def plugin_frame(error: BaseException, plugins: list[Plugin]) -> str | None:
    """Where in a plugin's own file ``error`` was raised (its innermost frame
    there), as ``FILE:LINE in FUNCTION``; None where no plugin's code raised."""
    files = {os.path.realpath(p.path) for p in plugins if p.path}
    where = None
    for frame in traceback.extract_tb(error.__traceback__):
        if os.path.realpath(frame.filename) in files:
            where = f"{frame.filename}:{frame.lineno} in {frame.name}"
    return where


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_plugins(specs) -> list[Plugin]:
    """Imports each plugin (a ``.py`` file's path, a module's name, or an
    installed entry point's name) once a process, in order; raises ScenarioError in one line naming the plugin
    when it is missing, does not compile, raises, or registers a tag another
    module already registered."""
    return [load_plugin(spec) for spec in (specs or ())]


def load_plugin(spec: str) -> Plugin:
    spec = str(spec)
    # A name is an installed entry point's first, else a module's.
    module = None if _is_a_path(spec) else (entry_point_module(spec) or spec)
    path = _plugin_file(spec, module)
    key = str(path)
    if key in _LOADED:
        return _LOADED[key]
    sha = file_sha256(path)
    name = f"activeeye_plugin_{path.stem}_{sha[:8]}" if module is None else module
    plugin = Plugin(spec=spec, path=key, sha256=sha, module=name)
    try:
        if _is_a_path(spec):
            module_spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(module_spec)
            # Registered before it runs: dataclasses resolve their module by name.
            sys.modules[name] = module
            try:
                module_spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
        else:
            importlib.import_module(module)
    except SyntaxError as e:
        raise ScenarioError(f"--plugin {spec}: syntax error at line {e.lineno}: {e.msg}") \
            from None
    except (ScenarioError, RegistryError) as e:
        raise ScenarioError(f"--plugin {spec}: {e}") from None
    except Exception as e:  # a plugin's own failure, named for the user
        raise ScenarioError(f"--plugin {spec}: importing it raised {type(e).__name__}: {e}") \
            from None
    except SystemExit as e:  # a plugin that ends the process on import
        raise ScenarioError(f"--plugin {spec}: importing it called sys.exit({e.code!r})") \
            from None
    _LOADED[key] = plugin
    return plugin


def _is_a_path(spec: str) -> bool:
    return spec.endswith(".py") or "/" in spec or Path(spec).is_file()


def entry_point_module(name: str) -> str | None:
    """The module an installed package's entry point ``name`` in the group
    ``activeeye_drake.plugins`` names (None: no such entry point)."""
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if entry.name == name:
            return entry.module
    return None


def installed_plugins() -> list[str]:
    """The names of every entry point in the group, for a message."""
    return sorted(e.name for e in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP))


def _plugin_file(spec: str, module: str | None) -> Path:
    """The file a plugin names (resolved): ``spec`` itself, or the file of
    ``module``; ScenarioError when there is none."""
    if module is None:
        path = Path(spec).expanduser()
        if path.is_dir():
            raise ScenarioError(f"--plugin {spec} is a directory, not a Python file")
        if not path.is_file():
            raise ScenarioError(f"--plugin {spec}: no such file")
        return path.resolve()
    try:
        found = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        found = None
    if found is None or not found.origin or not Path(found.origin).is_file():
        if module != spec:
            raise ScenarioError(f"--plugin {spec}: its entry point names the module {module}, "
                                "which cannot be imported")
        installed = installed_plugins()
        raise ScenarioError(f"--plugin {spec}: no such file, importable module or installed "
                            f"plugin (entry points in {ENTRY_POINT_GROUP}: "
                            f"{', '.join(installed) if installed else 'none'})")
    return Path(found.origin).resolve()


def check_same_plugins(out_dir: Path, recorded: list[dict], plugins: list[Plugin]) -> None:
    """Refuses (ScenarioError) a rerun of a campaign whose plugins are not
    the ones it was started with, file for file and byte for byte."""
    now = {p.path: p.sha256 for p in plugins}
    before = {p["path"]: p["sha256"] for p in recorded}
    for path, sha in before.items():
        if path not in now:
            raise ScenarioError(f"{out_dir} was started with --plugin {path}; rerun it with "
                                "that plugin to resume, or give a new --out")
        if now[path] != sha:
            raise ScenarioError(f"{out_dir} was started with another version of the plugin "
                                f"{path} (SHA-256 {sha[:12]}, now {now[path][:12]}); rerun "
                                "it with that version to resume, or give a new --out")
    for path in now:
        if path not in before:
            raise ScenarioError(f"{out_dir} was started without --plugin {path}; give a "
                                "new --out for a campaign with it")
