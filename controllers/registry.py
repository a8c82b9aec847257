"""Controllers by name: the CLI, the tasks and the batch runner find them here.

A controller registers itself with ``@register("name")``. Controllers with heavy
dependencies (torch) are registered lazily by module path, so that running
another controller never imports them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

from controllers.base import Controller
from sim.errors import ConfigError, UserError

_CLASSES: dict[str, type[Controller]] = {}
_LAZY: dict[str, str] = {}  # name -> "module:attribute", imported on first use
# The whole-vehicle controllers (controllers.coupled.COUPLED, kept there so that a registered
# controller's run never imports them): their names are taken, by module.
_WHOLE_VEHICLE: dict[str, str] = {}


def register(name: str) -> Callable[[type[Controller]], type[Controller]]:
    """Class decorator: makes ``cls`` available as controller ``name``."""
    if not name.isidentifier() or name == "all":
        raise ValueError(f"controller name {name!r} must be an identifier other than 'all'")

    def decorate(cls: type[Controller]) -> type[Controller]:
        if not (isinstance(cls, type) and issubclass(cls, Controller)):
            raise TypeError(f"{cls!r} registered as {name!r} is not a Controller subclass")
        taken = _taken_by(name, cls)
        if taken:
            raise ValueError(f"controller name {name!r} is taken by {taken}; register yours under another name")
        _CLASSES[name] = cls
        _LAZY.pop(name, None)
        return cls

    return decorate


def _taken_by(name: str, cls: type) -> str | None:
    """What already holds controller ``name`` if it is not ``cls``: a class (module and name), a
    lazily imported one, or a whole-vehicle controller; None when the name is free."""
    known = _CLASSES.get(name)
    if known is not None and known is not cls:
        built_in = "the built-in " if known.__module__.startswith("controllers.") else ""
        return f"{built_in}{known.__module__}.{known.__qualname__}"
    target = _LAZY.get(name)
    if target is not None and target != f"{cls.__module__}:{cls.__qualname__}":
        return f"the built-in {target.replace(':', '.')}"
    if name in _WHOLE_VEHICLE:
        return f"the built-in whole-vehicle controller of {_WHOLE_VEHICLE[name]} (every vehicle)"
    return None


def reserve_whole_vehicle(name: str, module: str) -> None:
    """Marks ``name`` as a whole-vehicle controller of ``module`` (built by ``controllers.coupled``)."""
    _WHOLE_VEHICLE[name] = module


def whole_vehicle_names() -> tuple[str, ...]:
    return tuple(_WHOLE_VEHICLE)


def register_lazy(name: str, target: str) -> None:
    """Registers controller ``name`` to be imported from ``"module:Class"`` when first used."""
    if name not in _CLASSES:
        _LAZY[name] = target


def names() -> tuple[str, ...]:
    """Every registered controller name, in registration order."""
    return tuple(dict.fromkeys([*_CLASSES, *_LAZY]))


def loaded_class(name: str) -> type[Controller] | None:
    """The class of controller ``name`` if it is imported already (never imports a lazy one), else None."""
    return _CLASSES.get(name)


def controller_class(name: str) -> type[Controller]:
    """Returns the class registered as ``name``.

    Raises:
        UserError: no controller has that name (the message lists the choices).
    """
    if name in _CLASSES:
        return _CLASSES[name]
    if name in _LAZY:
        module_name, _, attribute = _LAZY[name].partition(":")
        cls = getattr(importlib.import_module(module_name), attribute)
        return register(name)(cls)
    if name in _WHOLE_VEHICLE:
        raise UserError(f"controller {name!r} is a whole-vehicle controller ({_WHOLE_VEHICLE[name]}), which "
                        f"sim.run, sim.batch and sim.benchmark run on every vehicle; here choose one of: "
                        f"{', '.join(names())}")
    raise UserError(f"unknown controller {name!r}; choose one of: {', '.join(names())}")


def make(
    name: str,
    control_period_s: float,
    params: Mapping[str, Any] | None = None,
    force_limit_n: float | None = None,
    where: str | None = None,
) -> Controller:
    """Builds controller ``name`` from its config parameters.

    Args:
        name: a registered controller name.
        control_period_s: time between two calls, s.
        params: the ``controllers.<name>`` mapping of a config (None: the class defaults).
        force_limit_n: the actuator's bound on |F|, N, or None if unlimited.
        where: where ``params`` came from, for error messages.

    Raises:
        UserError: unknown name. ConfigError: a parameter is not allowed.
    """
    cls = controller_class(name)
    built = cls.params_from_mapping(params, where or f"controllers.{name}")
    try:
        controller = cls(built, control_period_s, force_limit_n)
        controller.reset()  # every episode starts with it: a reset() that raises fails here, before any work
    except UserError:
        raise
    except SystemExit as stop:  # ending the program is not a controller's call (issue 9)
        raise UserError(f"controller {name!r} ({cls.__module__}.{cls.__qualname__}) cannot be built: "
                        f"it called sys.exit({stop.code!r})") from None
    except Exception as error:  # a user's controller that cannot be built: abstract, or raising in __init__
        raise UserError(f"controller {name!r} ({cls.__module__}.{cls.__qualname__}) cannot be built: "
                        f"{type(error).__name__}: {_shorten(error)}") from None
    return controller


def _shorten(error: Exception) -> str:
    text = " ".join(str(error).split())
    return text if len(text) <= 160 else f"{text[:160]}..."


__all__ = ["ConfigError", "register", "register_lazy", "names", "controller_class", "make"]
