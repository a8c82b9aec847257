"""Where config files are (the shipped ones are package data), and a file read as a mapping of keys."""

import importlib.resources
import pathlib
from collections.abc import Mapping
from typing import Any

from sim import inputs, limits
from sim.errors import ConfigError

# The shipped configs are package data (the ``configs`` package), found through the package
# whether it is a checkout or an installed wheel.
CONFIG_DIR = pathlib.Path(str(importlib.resources.files("configs")))
# Top-level packages that ship data files a config may name by a relative path.
DATA_PACKAGES = ("configs", "controllers", "models")
DEFAULT_CONFIG_PATH = CONFIG_DIR / "default.yaml"


def resolve_path(path: str | pathlib.Path, written_in: str | pathlib.Path | None = None) -> pathlib.Path:
    """A relative path is taken from the working folder if it exists there, else from the
    package data it names (``configs/paper.yaml``, ``configs/roads/example_profile.csv``,
    ``controllers/weights/nn_default.pt``: the first part is a package of ``DATA_PACKAGES``),
    so that shipped files are found from any folder, in a checkout or an installed wheel.

    ``written_in``: the file that names ``path``. A path written in a shipped file (the
    ``base_config: configs/default.yaml`` of a shipped sweep) means the shipped file it names,
    first: a user's own ``configs/default.yaml`` in the working folder does not replace it."""
    given = pathlib.Path(path)
    shipped = _shipped(given)
    if shipped is not None and written_in is not None and _is_package_data(pathlib.Path(written_in)):
        return shipped
    try:
        if given.is_absolute() or given.exists():
            return given
    except (OSError, ValueError):  # a name too long, a NUL: the reader says so in one line
        return given
    return given if shipped is None else shipped


def _shipped(given: pathlib.Path) -> pathlib.Path | None:
    """The package data file a relative path names (``configs/...``), if there is one."""
    parts = given.parts
    if given.is_absolute() or len(parts) < 2 or parts[0] not in DATA_PACKAGES:
        return None
    try:
        shipped = pathlib.Path(str(importlib.resources.files(parts[0]).joinpath(*parts[1:])))
        return shipped if shipped.exists() else None
    except (OSError, ValueError):
        return None


def _is_package_data(path: pathlib.Path) -> bool:
    """Whether ``path`` is a file of the installed (or checked-out) data packages."""
    try:
        where = path.resolve()
        return any(where.is_relative_to(pathlib.Path(str(importlib.resources.files(name))).resolve())
                   for name in DATA_PACKAGES)
    except (OSError, ValueError):
        return False


def read_yaml(path: pathlib.Path) -> Mapping[str, Any]:
    """The mapping a YAML file holds: a regular file of at most 1 MiB, without what no config can use (sim.inputs)."""
    text = inputs.read_text(path, "config", limits.MAX_CONFIG_BYTES)
    data = inputs.load_yaml(text, str(path))
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: top level must be a mapping of keys, not {type(data).__name__}")
    return data
