# Robustness to model uncertainty (the paper's claim for the NN controller, Section 4):
# every controller on the road step and the bump, on Table 1's plant and on perturbed ones.
# python -m sim.batch configs/sweeps/robustness.yaml   (docs/batch.md; results in runs/sweeps/robustness/)
# 10 controllers x 2 roads x 88 plants = 1,760 five-second episodes.
description: m1, k1, c1 each +/-20 %, a loaded bus (m1 +40 %), and 80 Monte Carlo plants
base_config: configs/default.yaml   # Table 1, the 20 kN actuator; configs/paper.yaml: unlimited
duration_s: 5.0                     # the paper's figures span 0-5 s
controllers: [passive, p, pi, pd, pid, nn, skyhook, groundhook, hybrid, lqr]
roads:
  step: {}                          # the paper's 0.1 m step (roads.step of the base config)
  bump: {}                          # 0.08 m x 3 m at 10 m/s
seeds: [0]                          # both roads are deterministic: one seed
plants:
  - name: nominal                   # Table 1
  - name: m1 +/-20 %                # relative changes: m1 = 2500 kg x (1 + value)
    m1: {values: [-0.2, 0.2]}
  - name: k1 +/-20 %                # a softer or stiffer spring
    k1: {values: [-0.2, 0.2]}
  - name: c1 +/-20 %                # worn or new dampers
    c1: {values: [-0.2, 0.2]}
  - name: loaded (m1 +40 %)         # a full bus
    m1: {values: [0.4]}
  - name: monte carlo               # all three uncertain at once, uniform
    draws: 80
    seed: 2004
    m1: {uniform: [-0.2, 0.4]}
    k1: {uniform: [-0.2, 0.2]}
    c1: {uniform: [-0.2, 0.2]}
