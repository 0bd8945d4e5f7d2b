# The default mission: the paper's thermal claim shown by the node system. Three hours on the
# 140 degC surface (Table 1 and 2: C 1000 J/K, L_E 0.2 m, Q_R 4 W) for a rover that came to rest
# upside down, its radiator facing the hot surface (rover.deploy B: A on the ground, B on top).
# The active rover holds its range with what it has on the surface: thermal hops when the
# temperature trend reaches 60 degC within the margin (deploy B from this face), the paper's
# law in flight, rest cooling once upright (docs/thermal_mission.md). The same scenario then
# runs with the passive rover (radiator always exposed), side by side in summary.json
# (`passive`) and plots/thermal_compare.png.
mission:
  name: thermal-3h
  duration_s: 10800.0          # sim-time limit [s]
  hops: 0                      # no commanded hops: every hop is the controller's own (thermal)
  compare_passive: true        # then the same scenario with the passive rover
  rover: {deploy: B}           # starts upside down: the radiator faces the surface
  realtime: false              # lockstep (fast, deterministic); true: paced to the wall clock
  heartbeat_timeout_s: 5.0     # wall time without a heartbeat that counts as a dead node
  startup_timeout_s: 60.0
  hop_timeout_s: 600.0         # wall time for one hop's result
  node_overrides:              # parameters on top of each node's YAML
    plant: {truth_rate_hz: 10.0, clock_every_ticks: 5}
