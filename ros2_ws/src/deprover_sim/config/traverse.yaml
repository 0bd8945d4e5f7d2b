# The scenario of `scripts/deprover mission --target-x M` when no --config is given: the rover
# upright as deployed, the thermal law active, the traverse's own sim-time limit (300 s per
# allowed hop) and no passive comparison.
mission:
  name: traverse
  node_overrides:
    plant: {truth_rate_hz: 10.0, clock_every_ticks: 5}
