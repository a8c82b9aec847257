# The sensor of configs/design/full_preview.yaml, over configs/default.yaml: a 2-m scan (100 samples at 20 m/s) that
# reaches the controller 50 ms (50 periods) late. A wheel's own scan then previews 50 samples (sim.suite.preview: a
# stale scan is re-registered, level beyond its end); a rear wheel reading the front's record (preview.rear:
# wheelbase) gets its scans 300 periods old at 20 m/s by design and 0 s late: all 100.
preview:
  range_m: 2.0
  delay_s: 0.05
