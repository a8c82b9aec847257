"""Exceptions a user can cause. Each subclasses a builtin so callers catch it normally."""


class UserError(ValueError):
    """Bad input from a user: entry points print it as one line and exit with 2."""


class ConfigError(UserError):
    """A configuration file or option holds a value that is not allowed."""


class DivergenceError(RuntimeError):
    """The simulation left the finite numbers or MuJoCo raised a warning."""


def number_hint(value) -> str:
    """Explains a number that YAML read as text: PyYAML (YAML 1.1) reads ``1e3`` and ``2.5e3``
    as strings; only a signed exponent after a decimal point (``2.5e+3``) is a float."""
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return ""
        if number != number or number in (float("inf"), float("-inf")):
            return ""
        return f" (YAML reads {value} as text: write e.g. 2.5e+3, with a point and a signed exponent, or 2500.0)"
    return ""


class MissingExtraError(ModuleNotFoundError, UserError):
    """An optional extra of pyproject.toml (``rl``, ``dev``) is not installed.

    Both an ImportError (``import sim.envs.quarter`` without Gymnasium fails as an import does)
    and a UserError (entry points print it as one line and exit with 2).
    """
