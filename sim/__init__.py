"""Quarter-bus active suspension: dm_control suite, episodes, metrics and CLIs.

``sim.load(task_name, task_kwargs=None, environment_kwargs=None)`` returns a
viewer-free ``dm_control.rl.control.Environment``, as ``suite.load`` does.
"""


def load(task_name, task_kwargs=None, environment_kwargs=None):
    """See ``sim.suite.tasks.load`` (imported here lazily, so that ``import sim`` stays light)."""
    from sim.suite.tasks import load as _load

    return _load(task_name, task_kwargs, environment_kwargs)
