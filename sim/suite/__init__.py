"""The dm_control suite of the buses: Physics accessors, tasks, the episode loops and the trace.

``sim.suite.load(domain_name, task_name, task_kwargs=None, environment_kwargs=None)``
returns a viewer-free ``dm_control.rl.control.Environment``, as
``dm_control.suite.load`` does, with the vehicles as domains (``quarter_bus``,
``half_bus``, ``full_bus``; ``sim.suite.tasks.DOMAINS``)::

    env = sim.suite.load("full_bus", "pothole", task_kwargs={"random": 0})
"""


def load(domain_name, task_name, task_kwargs=None, environment_kwargs=None):
    """See ``sim.suite.tasks.load`` (imported here lazily, so that ``import sim.suite`` stays light)."""
    from sim.suite.tasks import load as _load

    return _load(domain_name, task_name, task_kwargs, environment_kwargs)
