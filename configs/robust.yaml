# hinf's robust design (docs/robust.md, "A robust design"): the spring's and damper's uncertainty pulled out as
# Delta (k1 +/-20 %, c1 +/-80 %), stable on every plant of both robustness sweeps. Laid over configs/default.yaml:
#   python -m sim.run --ctrl hinf --config configs/robust.yaml
#   python -m sim.benchmark --ctrl hinf --config configs/robust.yaml
#   python -m sim.run --vehicle full_bus --road pothole --ctrl hinf --config configs/robust.yaml   (one per corner)
controllers:
  hinf:
    preset: robust_comfort   # or robust_balanced, robust_road_holding
