"""The environments' two kinds of action: one force per station, or the body's forces (``action="body"``).

* ``stations`` (the default): ``Box(-1, 1, (stations,))``, each station's force as a fraction of
  ``actuator.force_limit_n``, in station order.
* ``body`` (the half and full bus): ``Box(-1, 1, (body dofs,))``, the body's generalised forces --
  heave force, pitch moment, roll moment on the full bus -- each as a fraction of the most the
  corners can give it: heave N x F_max, pitch sum |x_c| x F_max, roll sum |y_c| x F_max (N, N m).
  The wanted forces Q go to the corners as the coupled controllers send theirs
  (``controllers.coupled_base.corner_to_modal_map`` T, ``controllers.box_distribution``): the
  corner forces nearest to T F = Q within |F_c| <= F_max, of least norm (pinv(T) Q when that is
  inside the box). The reward and ``info["force_n"]`` are of the corner forces applied.
"""

from __future__ import annotations

import numpy as np

from sim.errors import UserError

ACTION_KINDS = ("stations", "body")


class ActionMap:
    """How an action in [-1, 1] becomes the stations' forces, N (module text).

    Args:
        kind: ``stations`` or ``body``.
        vehicle: the vehicle's name; ``body`` needs a bus.
        config: the episode's config (its bus gives T).
        force_limit_n: F_max, N.
        stations: the vehicle's station names.
    """

    def __init__(self, kind: str, vehicle: str, config, force_limit_n: float, stations):
        if kind not in ACTION_KINDS:
            raise UserError(f"action {kind!r}: choose one of {', '.join(ACTION_KINDS)}")
        if kind == "body" and vehicle == "quarter_bus":
            raise UserError("action 'body': the quarter bus's one force is its body's heave force already; "
                            "use action='stations'")
        self.kind, self.body = kind, kind == "body"
        self.force_limit_n = float(force_limit_n)
        self.size = len(stations)
        if self.body:
            from controllers.box_distribution import BoxDistribution
            from controllers.coupled_base import corner_to_modal_map
            from sim.suite.vehicles import bus_parameters

            t = corner_to_modal_map(bus_parameters(config, vehicle))
            self.size = len(t)
            self.modal_scales = np.abs(t).sum(axis=1) * self.force_limit_n  # the most the corners give each mode
            self._distribute = BoxDistribution(t, self.force_limit_n)

    def forces(self, fractions: np.ndarray) -> np.ndarray:
        """The corner forces, N, of ``body`` fractions (one action, or one per row): the box distribution of
        Q = fractions x the modal scales."""
        q = np.asarray(fractions, dtype=float) * self.modal_scales
        if q.ndim == 1:
            return self._distribute(q)
        return np.array([self._distribute(row) for row in q])
