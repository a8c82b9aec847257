# The actuator and bump where mpc's constraints bind (docs/design.md, "mpc as a simulated family"): a 2 kN force
# limit (the QP's hard bound, reached on the bump) and a 10 cm bump (clipped LQR's travel passes the 80 mm bump
# stops, the rattle space mpc holds as a soft bound). Laid over configs/default.yaml:
#   python -m sim.run --ctrl mpc --road bump --config configs/mpc_limits.yaml
#   python -m sim.design configs/design/quarter_mpc.yaml   (its base config)
actuator:
  force_limit_n: 2000.0
roads:
  bump:
    height_m: 0.1
