"""Videos and stills of the bus (``python -m render.X``).

Imports ``sim`` first: its finder (``sim._ProjectPackages``) then takes ``models``, ``configs`` and
``controllers`` from the project, not from a same-named module in the working folder.
"""

import sim  # noqa: F401  (before anything of render imports models or configs)
