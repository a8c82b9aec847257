# The paper's network trained off line on the comfort objective (issue 24, docs/nn.md), laid over
# configs/default.yaml:
#   python -m sim.run --ctrl nn --config configs/nn_comfort.yaml [--vehicle half_bus|full_bus]
# Each vehicle's weights were written by python -m sim.train --vehicle V --ctrl nn --objective comfort (seed 0,
# the P term beside), on that vehicle's linear plant; on a bus the one network runs at every corner. They run
# frozen beside the P term they were trained with (controllers.nn refuses other settings).

controllers:
  nn:
    weights:
      quarter_bus: controllers/weights/nn_comfort.pt
      half_bus: controllers/weights/nn_comfort_half_bus.pt
      full_bus: controllers/weights/nn_comfort_full_bus.pt
    learn_online: false    # on-line feedback-error learning would teach the P term's objective instead
    kp: 126143.0           # the P term of Fig. 3 the weights were trained beside (0.0: a file trained without it)
