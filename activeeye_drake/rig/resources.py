"""Where the shipped data files live: the repository's models/ and sims/.

An installed wheel carries them as the data packages ``activeeye_drake.models``
and ``activeeye_drake.sims``; a source checkout (or an editable install run from
the repository) reads them beside the package.
"""

import functools
import re
from importlib.resources import files
from pathlib import Path


def _data_file(kind: str, filename: str) -> Path:
    beside_package = Path(__file__).resolve().parents[2] / kind
    if beside_package.is_dir():
        path = beside_package / filename
    else:
        # A data package without __init__.py resolves to a MultiplexedPath,
        # whose joinpath gives a real file path.
        path = Path(str(files(f"activeeye_drake.{kind}").joinpath(filename)))
    if not path.is_file():
        raise FileNotFoundError(f"{kind} file not found: {path}")
    return path


def model_path(filename: str) -> Path:
    """Path of a model file in models/."""
    return _data_file("models", filename)


def scenario_path(filename: str) -> Path:
    """Path of a scenario file in sims/."""
    return _data_file("sims", filename)


@functools.lru_cache(maxsize=None)
def model_text(filename: str, collision_geometry: bool = True) -> str:
    """The SDFormat text of one model of models/, without its collision
    elements unless ``collision_geometry``. The models use no files but
    their own, so they parse from this text alone: Drake parses a model
    from a string in about 2 ms, from its file in about 130 ms (measured
    for models/reference_disk.sdf), and a rig parses six."""
    text = model_path(filename).read_text()
    if not collision_geometry:
        text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
    return text
