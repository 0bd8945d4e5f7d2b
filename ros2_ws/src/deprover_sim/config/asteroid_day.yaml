# An asteroid day (beyond the paper): two full rotations of a Ryugu-like body (7.63 h) at the
# equator, from local sunrise; the sun and the surface follow local time (docs/thermal_mission.md:
# surface 140 degC under the overhead sun, -70 degC at night), the sun sensor sees nothing at
# night. A hop each morning (local 10 h); the thermal law, rest cooling and thermal hops act
# throughout.
#   scripts/deprover mission --config ros2_ws/src/deprover_sim/config/asteroid_day.yaml
mission:
  name: asteroid-day
  duration_s: 54936.0          # two rotations
  schedule:
    - {at_s: 4578.0}           # local 10 h on the first day (the sun at 60 deg, as in the paper)
    - {at_s: 32046.0}          # local 10 h on the second day
  rover: {rotation_period_s: 27468.0, site_latitude_deg: 0.0, local_time_start_h: 6.0}
  node_overrides:
    plant: {truth_rate_hz: 10.0, clock_every_ticks: 5}
