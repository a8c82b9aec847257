# A design study of the quarter bus over a 10 cm speed bump with a 2 kN actuator (python -m sim.design,
# docs/design.md): mpc (controllers/mpc.py, its horizon and cost references searched) with the force limit and
# the rattle space as constraints of its QP, searched on simulation alone (each design driven over the bump for
# 2.5 s in the lean loop of sim.run), beside lqr of the same references clipped to the same limit (simulated the
# same way). No ISO road, so no stationary constraint; the objectives are the episode's own metrics.
name: quarter_mpc
vehicle: quarter_bus
base_config: configs/mpc_limits.yaml
roads:
  - {road: bump, duration_s: 2.5}
objectives: [vdv_m_s1_75, peak_deflection_m]
families:
  mpc: {horizon: [5, 60], travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [200.0, 20000.0]}
  lqr: {travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [200.0, 20000.0]}
search: {trials: 24, population: 8, seed: 0}
verify: {points: 0}   # the transient objectives are simulated already
