"""Exceptions a user can cause. Each subclasses a builtin so callers catch it normally."""


class UserError(ValueError):
    """Bad input from a user: entry points print it as one line and exit with 2."""


class ConfigError(UserError):
    """A configuration file or option holds a value that is not allowed."""


class DivergenceError(RuntimeError):
    """The simulation left the finite numbers or MuJoCo raised a warning."""
