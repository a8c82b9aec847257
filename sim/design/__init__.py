"""Design studies (``python -m sim.design``): Pareto fronts of linear controllers from the exact
stationary statistics, the LQ trade-off limit, and their MuJoCo verification (docs/design.md)."""
