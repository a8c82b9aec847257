# The plant of configs/design/quarter_nonlinear.yaml: the bump stops and tyre lift-off of docs/nonlinear.md on,
# over configs/default.yaml (their travel and stiffness: that file's nonlinear section, an assumption of this
# project).
nonlinear:
  bump_stops: true
  tyre_liftoff: true
