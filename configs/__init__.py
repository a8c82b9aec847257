"""The shipped configurations, as package data: default.yaml, paper.yaml, realistic.yaml, the
example CSV road (roads/) and the sweeps (sweeps/). Read through ``importlib.resources``
(``sim.config.CONFIG_DIR``, ``sim.config.resolve_path``), so that an installed wheel finds them."""
