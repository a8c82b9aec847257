# A design study of the half bus over a 10 cm speed bump with a 2 kN actuator at each corner (python -m sim.design,
# docs/design.md): the whole-vehicle full_mpc (controllers/mpc_coupled.py, its horizon and full_lqr's cost
# references searched) with the corners' force limits and rattle space as constraints of its QP, searched on
# simulation alone (each design driven over the bump for 2.5 s in the lean loop of sim.run), beside full_lqr of
# the same references clipped to the same limit (simulated the same way): configs/design/quarter_mpc.yaml's study
# on the bus. The objectives are the worst seat's VDV and the worst corner's peak travel.
name: half_mpc
vehicle: half_bus
base_config: configs/mpc_limits.yaml
roads:
  - {road: bump, duration_s: 2.5}
objectives: [vdv_m_s1_75, peak_deflection_m]
families:
  full_mpc: {horizon: [5, 60], travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [200.0, 20000.0]}
  full_lqr: {travel_ref_m: [0.005, 0.5], tyre_ref_m: [0.0005, 0.05], force_ref_n: [200.0, 20000.0]}
search: {trials: 24, population: 8, seed: 0}
verify: {points: 0}   # the transient objectives are simulated already
