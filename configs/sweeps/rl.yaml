# The RL baseline against the classic controllers and the paper's network on perturbed plants
# (docs/rl.md): the rl policy was trained on m1 -20..+40 %, k1 and c1 +/-20 % (sim/envs/training.py);
# these are other draws of the same ranges, and a loaded bus beyond them (m1 +60 %).
# python -m sim.batch configs/sweeps/rl.yaml   (results in runs/sweeps/rl/)
# 5 controllers x 2 roads x 22 plants = 220 five-second episodes.
description: rl against passive, skyhook, lqr and nn on Table 1, 20 Monte Carlo plants of the training ranges and m1 +60 %
base_config: configs/default.yaml
duration_s: 5.0
controllers: [passive, skyhook, lqr, nn, rl]
roads:
  step: {}
  bump: {}
seeds: [0]
plants:
  - name: nominal
  - name: monte carlo
    draws: 20
    seed: 15
    m1: {uniform: [-0.2, 0.4]}
    k1: {uniform: [-0.2, 0.2]}
    c1: {uniform: [-0.2, 0.2]}
  - name: beyond training (m1 +60 %)
    m1: {values: [0.6]}
