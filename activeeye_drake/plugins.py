"""A user's own control law (or estimator, or effect) from the user's own file.

``--plugin PATH_OR_MODULE`` imports a Python file (``examples/ibvs_mean.py``)
or an importable module (``my_lab.laws``) before the scenario is read, so
that the tags it registers (``@register_control_law``) are known to the
scenario's loader; campaign workers import the same plugins before their
first trial. What a plugin is, for provenance, is its file and that file's
SHA-256: a campaign's manifest records both, and a rerun with a plugin
changed is refused, as a rerun with another scenario is.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

from activeeye_drake.scenario import ScenarioError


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


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_plugins(specs) -> list[Plugin]:
    """Imports each plugin (a ``.py`` file's path, or a module name) once a
    process, in order; raises ScenarioError in one line naming the plugin
    when it is missing, does not compile, raises, or registers a tag another
    module already registered."""
    return [load_plugin(spec) for spec in (specs or ())]


def load_plugin(spec: str) -> Plugin:
    spec = str(spec)
    path = _plugin_file(spec)
    key = str(path)
    if key in _LOADED:
        return _LOADED[key]
    sha = file_sha256(path)
    name = f"activeeye_plugin_{path.stem}_{sha[:8]}" if _is_a_path(spec) else spec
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
            importlib.import_module(spec)
    except SyntaxError as e:
        raise ScenarioError(f"--plugin {spec}: syntax error at line {e.lineno}: {e.msg}") \
            from None
    except ScenarioError as e:
        raise ScenarioError(f"--plugin {spec}: {e}") from None
    except Exception as e:  # a plugin's own failure, named for the user
        raise ScenarioError(f"--plugin {spec}: importing it raised {type(e).__name__}: {e}") \
            from None
    _LOADED[key] = plugin
    return plugin


def _is_a_path(spec: str) -> bool:
    return spec.endswith(".py") or "/" in spec or Path(spec).is_file()


def _plugin_file(spec: str) -> Path:
    """The file a plugin names (resolved), or ScenarioError when there is none."""
    if _is_a_path(spec):
        path = Path(spec).expanduser()
        if path.is_dir():
            raise ScenarioError(f"--plugin {spec} is a directory, not a Python file")
        if not path.is_file():
            raise ScenarioError(f"--plugin {spec}: no such file")
        return path.resolve()
    try:
        found = importlib.util.find_spec(spec)
    except (ImportError, ValueError):
        found = None
    if found is None or not found.origin or not Path(found.origin).is_file():
        raise ScenarioError(f"--plugin {spec}: no such file or importable module")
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
