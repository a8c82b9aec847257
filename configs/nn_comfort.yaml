# The paper's network trained off line on the comfort objective (issue 24, docs/nn.md), laid over
# configs/default.yaml:
#   python -m sim.run --ctrl nn --config configs/nn_comfort.yaml
# The weights were written by python -m sim.train --ctrl nn --objective comfort (seed 0, the P term beside);
# they run frozen beside the P term they were trained with (controllers.nn refuses other settings).
# Quarter bus only: the half and full bus keep their own (P-taught) weights.

controllers:
  nn:
    weights:
      quarter_bus: controllers/weights/nn_comfort.pt
    learn_online: false    # on-line feedback-error learning would teach the P term's objective instead
    kp: 126143.0           # the P term of Fig. 3 the weights were trained beside (0.0: a file trained without it)
