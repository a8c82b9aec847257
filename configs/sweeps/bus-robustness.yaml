# Decoupled against coupled control of the full bus, over the uncertainty a real bus has: its load
# and where it sits (issue 13; the verdict: docs/coupled.md, "Robustness verdict").
# python -m sim.batch configs/sweeps/bus-robustness.yaml   (docs/batch.md; results in runs/sweeps/bus-robustness/)
# 14 controllers x 3 roads x 28 plants = 1,176 five-second episodes.
# Every controller is designed on the nominal bus (the base config) and then runs on each plant.
description: the full bus, nominal and loaded, off-centre, with other inertias, a worn damper, a low tyre, Monte Carlo
vehicle: full_bus
base_config: configs/default.yaml   # the full bus of docs/bus.md (10 t, 6 m x 2.1 m), 20 kN per corner
duration_s: 5.0
controllers:
  # decoupled: one quarter-bus controller per wheel station, on that station's own sensors
  [passive, p, pi, pd, pid, nn, skyhook, groundhook, hybrid, lqr,
  # coupled: one controller for the whole bus (controllers/coupled.py, full_lqr.py, nn_coupled.py)
   modal_skyhook, roll_skyhook, full_lqr, nn_coupled]
roads:
  pothole: {}                       # 5 cm x 1 m under the left track only, at 10 m/s: heave, pitch and roll
  bump: {}                          # the hump: 8 cm x 3 m under both tracks at 10 m/s
  iso: {road_class: C, speed_m_s: 20.0}   # ISO 8608 class C at 72 km/h, two coherent tracks
seeds: [0]                          # one ISO road (the same under every plant and controller)
plants:
  - name: nominal                   # the base config's bus
  - name: mass -20 %                # an empty bus, the centre of mass where it was
    mass_kg: {values: [-0.2]}
  - name: mass +20 %                # a full bus, the load spread evenly
    mass_kg: {values: [0.2]}
  - name: loaded rear               # 2 t of passengers over the rear axle: +20 %, centre of mass 0.5 m back
    mass_kg: {values: [0.2]}
    cg_x_m: {values: [-0.5]}
  - name: crowd left                # 1.5 t standing on the left: +15 %, centre of mass 0.2 m left
    mass_kg: {values: [0.15]}
    cg_y_m: {values: [0.2]}
  - name: crowd right               # the same on the right (the pothole is under the left track)
    mass_kg: {values: [0.15]}
    cg_y_m: {values: [-0.2]}
  # A long, narrow body has pitch and yaw inertias of nearly the sum of the three (a 12 m box: Iyy = 127,500,
  # Izz = 125,419, Ixx = 12,919 kg m^2), so a load spread along the bus changes both together: moving one
  # alone by 20 % breaks A + B >= C, which no rigid body does (refused in one line).
  - name: pitch inertia -20 %       # the load nearer the middle
    pitch_inertia_kg_m2: {values: [-0.2]}
    yaw_inertia_kg_m2: {values: [-0.2]}
  - name: pitch inertia +20 %       # the load at the ends
    pitch_inertia_kg_m2: {values: [0.2]}
    yaw_inertia_kg_m2: {values: [0.2]}
  - name: roll inertia -20 %
    roll_inertia_kg_m2: {values: [-0.2]}
  - name: roll inertia +20 %
    roll_inertia_kg_m2: {values: [0.2]}
  - name: worn damper fl            # the front left passive damper at a fifth of its rate
    fl.c1: {values: [-0.8]}
  - name: low tyre rr               # the rear right tyre 25 % softer
    rr.k2: {values: [-0.25]}
  - name: monte carlo               # everything uncertain at once, uniform
    draws: 16
    seed: 2004
    mass_kg: {uniform: [-0.2, 0.2]}
    pitch_inertia_kg_m2: {uniform: [-0.05, 0.05]}   # alone, as wide as A + B >= C allows with roll -20 %
    roll_inertia_kg_m2: {uniform: [-0.2, 0.2]}
    cg_x_m: {uniform: [-0.5, 0.5]}
    cg_y_m: {uniform: [-0.2, 0.2]}
    k1: {uniform: [-0.2, 0.2]}      # every corner by one factor
    c1: {uniform: [-0.5, 0.2]}
    k2: {uniform: [-0.2, 0.1]}
