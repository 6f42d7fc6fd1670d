"""activeeye_drake: guiding a robot arm with an active, uncalibrated stereo head,
simulated in Drake."""

import importlib.util as _util
import sys as _sys
from pathlib import Path as _Path

__version__ = "0.1.0"

# The repository's top-level analysis/ folder is this package's `analysis`
# subpackage: a wheel installs it there (pyproject's package-dir). Run from a
# source checkout, where this package is imported from the folder beside it,
# the same folder is registered under that name.
_analysis = _Path(__file__).resolve().parent.parent / "analysis"
if not (_Path(__file__).resolve().parent / "analysis").exists() and \
        (_analysis / "__init__.py").is_file() and "activeeye_drake.analysis" not in _sys.modules:
    _spec = _util.spec_from_file_location("activeeye_drake.analysis", _analysis / "__init__.py",
                                          submodule_search_locations=[str(_analysis)])
    _sys.modules[_spec.name] = _util.module_from_spec(_spec)
    _spec.loader.exec_module(_sys.modules[_spec.name])

# The built-in control laws and estimators register their YAML tags (servo/
# holds one module a law), and the render engines their names, before any
# scenario is read.
import activeeye_drake.servo  # noqa: E402,F401
import activeeye_drake.rig.render_engines  # noqa: E402,F401
