"""The optional extras of pyproject.toml, and the one-line error when a command needs one that is missing.

    gym = require("rl", "gymnasium")   # the module, or MissingExtraError naming the extra and the install

``rl``: Gymnasium and Stable-Baselines3 (``sim.envs``, ``python -m sim.train --ctrl rl``);
``dev``: the tests' tools and python-control (the independent reference of ``sim.frequency``);
``warp``: MuJoCo Warp (``python -m sim.batch --backend warp``, docs/warp.md).
"""

from __future__ import annotations

import importlib

from sim.errors import MissingExtraError

# extra -> the modules it provides (import names), as pyproject.toml's [project.optional-dependencies] lists them.
EXTRAS = {
    "rl": ("gymnasium", "stable_baselines3"),
    "dev": ("pytest", "pytest_benchmark", "hypothesis"),
    "warp": ("mujoco_warp",),
}


def install_hint(extra: str) -> str:
    return f"pip install -e '.[{extra}]' in a checkout, or pip install 'quarter-bus[{extra}]'"


def require(extra: str, module: str, what: str | None = None):
    """Imports ``module`` of ``extra``; a missing one is a ``MissingExtraError`` of one line.

    Args:
        extra: the extra's name in pyproject.toml (a key of ``EXTRAS``).
        module: the import name (``gymnasium``).
        what: who needs it, for the message (default: ``module``'s own name).

    Raises:
        MissingExtraError: ``module``, or a module it imports, is not installed.
    """
    if module not in EXTRAS.get(extra, ()):
        raise ValueError(f"{module!r} is not a module of the {extra!r} extra ({EXTRAS.get(extra)})")
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as error:
        missing = error.name or module
        # a module of the extra itself, or one of its own dependencies (a half-installed extra)
        detail = f"{missing} is not installed" if missing.split(".")[0] == module else \
            f"{module} needs {missing}, which is not installed"
        raise MissingExtraError(f"{what or module} needs the {extra} extra ({detail}): {install_hint(extra)}",
                                name=missing) from None
