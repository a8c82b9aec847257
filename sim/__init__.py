"""Quarter-bus active suspension: dm_control suite, episodes, metrics and CLIs.

``sim.load(domain_name, task_name, task_kwargs=None, environment_kwargs=None)`` returns a
viewer-free ``dm_control.rl.control.Environment``, as ``dm_control.suite.load`` does, with the
vehicles as domains (``quarter_bus``, ``half_bus``, ``full_bus``); ``sim.load(task_name, ...)``
is the same function with the quarter bus as the default domain.

Importing ``sim`` (every ``python -m sim.X`` does it first) makes the project's other top-level
packages come from where ``sim`` came from (``_ProjectPackages``), whatever the working folder holds.
"""

import importlib.machinery
import os
import sys

# The project's top-level packages beside sim (pyproject's packages.find), and the folder holding them
# all: site-packages for a wheel, the checkout for a source tree (an editable install maps it there).
PROJECT_PACKAGES = ("models", "configs", "controllers", "render")
PROJECT_HOME = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class _ProjectPackages:
    """Finds ``models``, ``configs``, ``controllers`` and ``render`` in ``PROJECT_HOME``, ahead of sys.path.

    ``python -m sim.run`` puts the working folder first on sys.path, so a user's ``models.py``,
    ``render.py`` or ``configs/`` package there would replace ours and break every command. Only
    these four names are redirected: the user's other modules there (``--plugin my_ctrl``) still
    import from the working folder. ``sim`` itself cannot be protected this way: a ``sim.py`` or a
    ``sim/`` package in the working folder is imported before any of our code runs (docs/layout.md).
    """

    @staticmethod
    def find_spec(name, path=None, target=None):
        if path is not None or name not in PROJECT_PACKAGES:  # a submodule follows its package's __path__
            return None
        return importlib.machinery.PathFinder.find_spec(name, [PROJECT_HOME])


# Once per process: a reloaded sim replaces its earlier finder instead of adding a second one.
sys.meta_path[:] = [finder for finder in sys.meta_path if getattr(finder, "__qualname__", None) != "_ProjectPackages"]
sys.meta_path.insert(0, _ProjectPackages)


def load(domain_name, task_name=None, task_kwargs=None, environment_kwargs=None):
    """The environment of ``task_name`` on vehicle ``domain_name`` (``sim.suite.tasks.load``).

    ``load("full_bus", "pothole", {"random": 0})`` is dm_control's form. A first argument that is
    no vehicle is a quarter-bus task, the arguments after it shifted by one:
    ``load("step", {"random": 0})`` is ``load("quarter_bus", "step", {"random": 0})``. No task
    name is a vehicle's name, so the two forms never meet.

    Raises:
        UserError: an unknown vehicle or task, or a vehicle without a task (the message lists the choices).
    """
    from sim.suite.tasks import DOMAINS, load as _load

    if domain_name in DOMAINS:
        if not isinstance(task_name, str):
            from sim.errors import UserError

            raise UserError(f"sim.load({domain_name!r}, ...): name one of the {domain_name}'s tasks second: "
                            f"{', '.join(DOMAINS[domain_name])}")
        return _load(domain_name, task_name, task_kwargs, environment_kwargs)
    if task_name is not None:  # load(task, task_kwargs[, environment_kwargs]): positional, shifted by one
        if environment_kwargs is not None:
            raise TypeError("sim.load(task_name, task_kwargs, environment_kwargs) takes at most three arguments "
                            "when its first is a quarter-bus task")
        task_kwargs, environment_kwargs = task_name, task_kwargs
    return _load("quarter_bus", domain_name, task_kwargs, environment_kwargs)
