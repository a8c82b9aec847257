"""Exceptions a user can cause. Each subclasses a builtin so callers catch it normally."""


class UserError(ValueError):
    """Bad input from a user: entry points print it as one line and exit with 2."""


class ConfigError(UserError):
    """A configuration file or option holds a value that is not allowed."""


class DivergenceError(RuntimeError):
    """The simulation left the finite numbers or MuJoCo raised a warning."""


def number_hint(value) -> str:
    """Explains a number that YAML read as text: PyYAML (YAML 1.1) reads ``1e3`` as a string."""
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return ""
        return f" (YAML reads {value} as text; write it with a decimal point, e.g. 1.0e3)"
    return ""
