"""Controllers of the quarter bus, found by name through the registry.

Importing this package registers the built-in controllers; the neural one is
registered lazily, so that torch is imported only when it is used.
"""

from controllers import passive, pid, skyhook, lqr  # noqa: F401  (registration)
from controllers import preview_lqr  # noqa: F401  (registration; road preview, docs/preview.md)
from controllers import semi_active  # noqa: F401  (issue 14: sa_skyhook, sa_groundhook, sa_hybrid and their on-off forms)
from controllers.base import Controller
from controllers.registry import controller_class, make, names, register, register_lazy, reserve_whole_vehicle

register_lazy("nn", "controllers.nn:NeuralController")  # imports torch only when used
register_lazy("rl", "controllers.rl:RLController")  # the PPO policy of python -m sim.train --ctrl rl (torch)
register_lazy("hinf", "controllers.hinf:HInf")  # python-control and slycot, imported only when used (docs/robust.md)
register_lazy("h2", "controllers.hinf:H2")
register_lazy("mpc", "controllers.mpc:MPC")  # OSQP, imported only when used (docs/robust.md, "MPC")
# The whole-vehicle controllers (controllers.coupled.COUPLED; a test holds the two lists equal):
# a plugin may not take their names.
for _name in ("modal_skyhook", "roll_skyhook", "full_lqr", "nn_coupled", "full_mpc", "rl_coupled"):
    reserve_whole_vehicle(_name, "controllers.coupled")

__all__ = ["Controller", "controller_class", "make", "names", "register", "register_lazy"]
