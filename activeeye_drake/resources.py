"""Where the shipped data files live: the repository's models/ and sims/.

An installed wheel carries them as the data packages ``activeeye_drake.models``
and ``activeeye_drake.sims``; a source checkout (or an editable install run from
the repository) reads them beside the package.
"""

from importlib.resources import files
from pathlib import Path


def _data_dir(kind: str) -> Path:
    beside_package = Path(__file__).resolve().parent.parent / kind
    if beside_package.is_dir():
        return beside_package
    return Path(str(files(f"activeeye_drake.{kind}")))


def model_path(filename: str) -> Path:
    """Path of a model file in models/."""
    path = _data_dir("models") / filename
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    return path


def scenario_path(filename: str) -> Path:
    """Path of a scenario file in sims/."""
    path = _data_dir("sims") / filename
    if not path.is_file():
        raise FileNotFoundError(f"scenario file not found: {path}")
    return path
